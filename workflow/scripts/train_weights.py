"""Train one learned family's shipped checkpoint on the weights-training routes: the .pt and its JSON card."""

from pathlib import Path

from qcsa.descriptors.learned.train_weights import TrainingSetup, train_family_weights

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
