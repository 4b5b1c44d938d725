"""The runtime table (LaTeX + CSV): QCSA's overhead (timed here, one thread), G-ICP/q and the gate cost (timed by
gate_timing) on the timed sequence, and MapClosures' ms per keyframe (timed by its closures job, its G-ICP pairs by
gate_timing)."""
# ruff: noqa: E402 (the thread variables are set before numpy is imported)

import os

for variable in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[variable] = "1"

from qcsa.config import GateConfig, LabelsConfig, QcsaConfig, RuntimeConfig, validate_subset
from qcsa.diagnostics.runtime import (
    AdmissionSettings,
    aliasing_heavy_sequence,
    machine_description,
    map_closures_files,
    read_gate_timing,
    runtime_rows,
    time_family_files,
)  # fmt: skip
from qcsa.io.files import read_csv
from qcsa.io.sequence import read_keyframes
from qcsa.report.runtime import MAP_CLOSURES_CAPTION, runtime_caption, write_runtime_table
from qcsa.rule_inputs import keyed

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
runtime, qcsa = RuntimeConfig.model_validate(params.runtime), validate_subset(QcsaConfig, params.qcsa)
labels, gate = LabelsConfig.model_validate(params.labels), GateConfig.model_validate(params.gate)
descriptors, sequences = params.descriptors, params.sequences
timed = aliasing_heavy_sequence(read_csv(inputs.dataset, "dataset table CSV"), sequences, runtime.sequence)
odometry = read_keyframes(keyed(inputs.keyframes, sequences)[timed.name])[["odo_x", "odo_y", "odo_z"]].to_numpy(float)
per_sequence = {key: keyed(inputs[key], descriptors, sequences) for key in ("scores", "folds", "gate")}
per_family = {key: keyed(inputs[key], descriptors) for key in ("top1_proposals", "top1_factors", "qcsa_factors")}
machine = machine_description()
log.info("timed sequence %s, %d repeats per family, one thread, %s", timed.name, runtime.repeats, machine)
settings, timings = AdmissionSettings.from_config(qcsa, labels, gate), []
family = params.map_closures_family  # MapClosures' closures' pairs in the gate timing (may be none)
timed_pairs = read_gate_timing(inputs.gate_timing, timed.name, descriptors, optional=[family])
for d in descriptors:
    files = {name: paths[d, timed.name] for name, paths in per_sequence.items()}
    files |= {key: paths[d] for key, paths in per_family.items()}
    timings.append(time_family_files(files, timed_pairs[d], odometry, settings, runtime.repeats,
                                     runtime.gate_sample_pairs))  # fmt: skip
rows = runtime_rows(timings)
log.info("\n%s", rows.to_string(index=False))
caption = runtime_caption(timed, runtime.repeats, qcsa.delta, machine, runtime.gate_sample_pairs)
map_closures = map_closures_files(keyed(inputs.map_closures, sequences)[timed.name],
                                  keyed(inputs.map_closures_factors, params.map_closures_policies),
                                  timed_pairs[family], runtime.gate_sample_pairs)  # fmt: skip
log.info("\n%s", map_closures.to_string(index=False))
write_runtime_table(rows, snakemake.output.tex, snakemake.output.csv, caption + MAP_CLOSURES_CAPTION, map_closures)
