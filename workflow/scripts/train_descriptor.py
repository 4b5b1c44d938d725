"""Train one learned family on the training sequences: checkpoint, loss record and loss-curve figure."""

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from qcsa.descriptors.learned.checkpoints import save_trained, training_text
from qcsa.descriptors.learned.training import train
from qcsa.descriptors.registry import build_descriptor
from qcsa.io.sequence import load_sequence, planar_poses

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
entry, name = snakemake.params.entry, snakemake.wildcards.descriptor
descriptor = build_descriptor(entry["kind"], entry["params"])
cfg = descriptor.training
sequences = [load_sequence(Path(path).parent) for path in snakemake.input.keyframes]
scans = [lambda s=s, k=k: s.scans.load(k) for s in sequences for k in range(len(s))]
positions = np.concatenate([planar_poses(s.keyframes, "ref")[:, :2] for s in sequences])
log.info("%s: %d keyframes of %s, %s", name, len(scans), [s.name for s in sequences], cfg)
result = train(descriptor, scans, positions, threads=snakemake.threads)
record = {"sequences": [s.name for s in sequences], "steps": cfg.steps, "seed": cfg.seed}
log.info("%s in %.1f s; loss first/last 10 steps %.4f / %.4f", training_text(record), result.seconds,
         np.mean(result.losses[:10]), np.mean(result.losses[-10:]))  # fmt: skip
save_trained(descriptor.network, snakemake.output.model, {**record, "seconds": result.seconds})
Path(snakemake.output.losses).write_text(
    json.dumps({**record, "seconds": result.seconds, "training": cfg.model_dump(), "loss": result.losses}, indent=2)
    + "\n"
)
window = max(1, cfg.steps // 20)
smooth = np.convolve(result.losses, np.ones(window) / window, mode="valid")
fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
ax.plot(np.arange(1, cfg.steps + 1), result.losses, color="0.75", lw=0.8, label="per step")
ax.plot(np.arange(window, cfg.steps + 1), smooth, color="C0", lw=1.5, label=f"mean of {window} steps")
ax.set(xlabel="step", ylabel="loss", title=f"{name}: {training_text(record)}, {result.seconds:.0f} s")
ax.legend()
fig.savefig(snakemake.output.figure, dpi=120)
