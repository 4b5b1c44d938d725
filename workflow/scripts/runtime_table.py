"""The runtime table (LaTeX + CSV): QCSA's overhead, G-ICP/q and gate cost on the timed sequence, one thread."""
# ruff: noqa: E402 (the thread variables are set before numpy is imported)

import os

for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"

from pathlib import Path

import pandas as pd

from qcsa.admission.factors import FactorSet
from qcsa.admission.proposals import read_proposals
from qcsa.calibration import FoldCalibration
from qcsa.config import GateConfig, LabelsConfig, QcsaConfig, RuntimeConfig, validate_subset
from qcsa.diagnostics.runtime import (
    AdmissionSettings,
    aliasing_heavy_sequence,
    machine_description,
    runtime_rows,
    time_family,
)  # fmt: skip
from qcsa.gate import read_gate_table
from qcsa.io.sequence import load_sequence
from qcsa.report.runtime import runtime_caption, write_runtime_table
from qcsa.rule_inputs import keyed
from qcsa.scores import ScoreFile

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
runtime, qcsa = RuntimeConfig.model_validate(params.runtime), validate_subset(QcsaConfig, params.qcsa)
settings = AdmissionSettings.from_config(
    qcsa, LabelsConfig.model_validate(params.labels), GateConfig.model_validate(params.gate)
)
descriptors, sequences = params.descriptors, params.sequences
timed = aliasing_heavy_sequence(pd.read_csv(inputs.dataset), sequences, runtime.sequence)
seq = timed.name
sequence = load_sequence(Path(keyed(inputs.keyframes, sequences)[seq]).parent)
odometry = sequence.keyframes[["odo_x", "odo_y", "odo_z"]].to_numpy(dtype=float)
scores, folds, gate = (keyed(paths, descriptors, sequences) for paths in (inputs.scores, inputs.folds, inputs.gate))
top1, top1_factors, qcsa_factors = (keyed(paths, descriptors) for paths in
                                    (inputs.top1_proposals, inputs.top1_factors, inputs.qcsa_factors))  # fmt: skip
machine = machine_description()
log.info("timed sequence %s, %d repeats per family, one thread, %s", seq, runtime.repeats, machine)
timings = [
    time_family(ScoreFile.load(scores[d, seq]), FoldCalibration.load(folds[d, seq]), read_gate_table(gate[d, seq]),
                sequence.scans, odometry, read_proposals(top1[d]),
                {"top1": FactorSet.load(top1_factors[d]), "qcsa": FactorSet.load(qcsa_factors[d])}, settings,
                runtime.repeats)  # fmt: skip
    for d in descriptors
]
rows = runtime_rows(timings)
log.info("\n%s", rows.to_string(index=False))
caption = runtime_caption(timed, runtime.repeats, qcsa.delta, machine)
write_runtime_table(rows, snakemake.output.tex, snakemake.output.csv, caption)
