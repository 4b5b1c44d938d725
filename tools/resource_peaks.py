"""Measured peak memory of the jobs the cluster memory model sizes, beside what the model asks for.

Reads a finished run's benchmark files (``results/<dataset>/benchmarks/``: Snakemake's ``max_rss``, MB) and the
sizes of each job's inputs, and prints one TSV row per job: rule, job, the model's inputs (keyframes, database
keyframes, descriptor bytes; a calibration job's keyframes per sequence, comma-separated), the measured peak and
the model's ``mem_mb`` (qcsa.pipeline.resources). Its output is ``tests/data/resource_peaks.tsv``, which
``tests/test_pipeline_resources.py`` checks the model against:

    .venv/bin/python tools/resource_peaks.py results/library_sim > tests/data/resource_peaks.tsv
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

from qcsa.config import validate_config
from qcsa.pipeline import resources
from qcsa.pipeline.worlds import merged_config

ROOT = Path(__file__).resolve().parents[1]
COLUMNS = ("rule", "job", "keyframes", "database_keyframes", "descriptor_bytes", "max_rss_mb", "model_mb")


def _peak_mb(path: Path) -> float:
    with path.open() as handle:
        return float(next(csv.DictReader(handle, delimiter="\t"))["max_rss"])


def job_rows(results: Path, config: dict) -> list[dict]:
    """One row per benchmarked score_matrix, transfer_scores, gate and calibration job of ``results``."""
    layout, bench, rows = resources.score_layout(config), results / "benchmarks", []
    for path in sorted((bench / "score_matrix").glob("*/*.tsv")):
        descriptor, seq = path.parent.name, path.stem
        stack = results / "descriptors" / descriptor / f"{seq}.npy"
        n, size = resources.keyframe_count(stack), stack.stat().st_size
        model = resources.score_matrix_mem_mb(layout, n, None, size)
        rows.append(dict(rule="score_matrix", job=f"{descriptor}/{seq}", keyframes=n, database_keyframes=0,
                         descriptor_bytes=size, max_rss_mb=_peak_mb(path), model_mb=model))  # fmt: skip
    for path in sorted((bench / "transfer_scores").glob("*/*.tsv")):
        descriptor, (query, database) = path.parent.name, path.stem.split("__")
        stacks = [results / "transfer" / "descriptors" / descriptor / f"{name}.npy" for name in (query, database)]
        n, m = map(resources.keyframe_count, stacks)
        size = sum(stack.stat().st_size for stack in stacks)
        rows.append(dict(rule="transfer_scores", job=f"{descriptor}/{path.stem}", keyframes=n, database_keyframes=m,
                         descriptor_bytes=size, max_rss_mb=_peak_mb(path),
                         model_mb=resources.score_matrix_mem_mb(layout, n, m, size)))  # fmt: skip
    for path in sorted((bench / "gate").glob("*/*.tsv")):
        n = resources.keyframe_count(results / "sequences" / path.stem / "keyframes.parquet")
        rows.append(dict(rule="gate", job=f"{path.parent.name}/{path.stem}", keyframes=n, database_keyframes=0,
                         descriptor_bytes=0, max_rss_mb=_peak_mb(path), model_mb=resources.gate_mem_mb(n)))  # fmt: skip
    for path in sorted((bench / "calibration").glob("*.tsv")):
        scores = [results / "scores" / path.stem / f"{seq}.npz" for seq in config["sequences"]]
        counts = [resources.keyframe_count(score_file) for score_file in scores]
        keyframes = ",".join(map(str, counts))
        rows.append(dict(rule="calibration", job=path.stem, keyframes=keyframes, database_keyframes=0,
                         descriptor_bytes=0, max_rss_mb=_peak_mb(path),
                         model_mb=resources.score_files_mem_mb(layout, counts)))  # fmt: skip
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="results/<dataset> of a finished run")
    parser.add_argument("--configfile", type=Path, action="append", default=[], help="overlay(s) the run used")
    args = parser.parse_args()
    config = validate_config(merged_config(ROOT, args.configfile)).model_dump()
    writer = csv.DictWriter(sys.stdout, COLUMNS, delimiter="\t", lineterminator="\n")
    writer.writeheader()
    writer.writerows(job_rows(args.results, config))


if __name__ == "__main__":
    main()
