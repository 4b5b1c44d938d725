"""Train one learned family's shipped checkpoint on the weights-training routes: the .pt and its JSON card."""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from qcsa.descriptors.learned.train_weights import train_family_weights
from qcsa.descriptors.learned.training_config import TrainingSetup

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
setup = TrainingSetup.model_validate(snakemake.params.setup)
sequence_dirs = {Path(path).parent.name: Path(path).parent for path in snakemake.input.sequences}
resume_path = Path(snakemake.params.resume_dir) / f"{setup.family}-{setup.config_hash()}.pt"
log.info("%s (config %s): training on %s, validating on %s, resume file %s", setup.family, setup.config_hash(),
         setup.training_sequences, setup.validation_sequences, resume_path)  # fmt: skip
card = train_family_weights(
    setup,
    sequence_dirs,
    weights_path=Path(snakemake.output.weights),
    card_path=Path(snakemake.output.card),
    resume_path=resume_path,
    threads=snakemake.threads,
    command=snakemake.params.command,
)
log.info("%s: %d steps in %.0f s (%.2f s/step), best recall@1 %.3f at step %d of %s; %s bytes, sha256 %s",
         setup.family, card["steps"], card["seconds"], card["seconds_per_step"], card["best_recall_at_1"],
         card["best_step"], [step for step, _ in card["validation"]][-1], card["file"]["bytes"],
         card["file"]["sha256"])  # fmt: skip

# The card's curves: loss per step (and a running mean) above, held-out recall@1 per validation below.
loss, validation = np.asarray(card["loss"]), np.asarray(card["validation"])
window = max(1, len(loss) // 50)
fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.5, 5.5), sharex=True, constrained_layout=True)
top.plot(np.arange(1, len(loss) + 1), loss, color="0.8", lw=0.6, label="per step")
top.plot(np.arange(window, len(loss) + 1), np.convolve(loss, np.ones(window) / window, "valid"), color="C0",
         lw=1.5, label=f"mean of {window} steps")  # fmt: skip
top.set(ylabel="training loss", title=f"{setup.family}: {card['steps']} steps, {card['seconds'] / 3600:.2f} h")
top.legend()
bottom.plot(validation[:, 0], validation[:, 1], marker="o", ms=3, color="C1")
bottom.axvline(card["best_step"], color="0.5", ls="--", lw=0.8, label=f"kept: step {card['best_step']}")
bottom.set(xlabel="step", ylabel="held-out recall@1", title=f"validation on {', '.join(setup.validation_sequences)}")
bottom.legend()
fig.savefig(snakemake.output.figure, dpi=110)
