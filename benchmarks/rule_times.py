"""Per-rule wall-time breakdown of a finished run from its Snakemake ``benchmark:`` records.

Reads every TSV under ``results/<dataset>/benchmarks/`` (read only). The first
path component names the rule's benchmark folder (``gate/ring_pp/lib01.tsv`` is
a ``gate`` job; a top-level ``runtime_table.tsv`` is the rule of that name; see
the ``benchmark:`` paths in workflow/rules/). Per rule: jobs, the sum of their
wall seconds ``s``, its share of the sum over all rules, mean, the longest job
and the summed ``cpu_time``; sorted by total. ``cpu_time`` is Snakemake's sampled
process CPU and under-counts jobs that compute in worker threads (a LoGG3D-Net
extraction on one worker thread: 12 s recorded for 29 s of measured batch time), so
read it as a lower bound, never as a parallel efficiency. Only rules with a ``benchmark:``
record are counted, and ``s`` sums job times (with ``-j2`` two jobs overlap), so
the span from the earliest job start (file time - s) to the last job end is
printed as well: the run's wall time if the records come from a single run.

    .venv/bin/python benchmarks/rule_times.py [--results results/library_sim] [--top 3]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


def job_records(benchmarks: Path) -> pd.DataFrame:
    """One row per benchmarked job: rule folder, job (path below it), wall s, cpu_time s, end time (epoch s)."""
    rows = []
    for path in sorted(benchmarks.rglob("*.tsv")):
        relative = path.relative_to(benchmarks)
        record = pd.read_csv(path, sep="\t")
        rule = relative.parts[0] if len(relative.parts) > 1 else relative.stem
        job = str(relative.with_suffix("")) if len(relative.parts) > 1 else relative.stem
        rows.append(
            {
                "rule": rule,
                "job": job,
                "s": float(record["s"].iloc[-1]),  # the last repeat if a rule benchmarks several
                "cpu_time": float(record["cpu_time"].iloc[-1]) if "cpu_time" in record else float("nan"),
                "end": path.stat().st_mtime,
            }
        )
    if not rows:
        raise SystemExit(f"{benchmarks}: no benchmark TSVs")
    return pd.DataFrame(rows)


def rule_table(jobs: pd.DataFrame) -> pd.DataFrame:
    """Per rule: jobs, total / mean / longest s, share of the total, the longest job, summed cpu_time; by total."""
    longest = jobs.loc[jobs.groupby("rule")["s"].idxmax(), ["rule", "job"]].set_index("rule")["job"]
    table = jobs.groupby("rule").agg(
        jobs=("s", "size"), total_s=("s", "sum"), mean_s=("s", "mean"), max_s=("s", "max"), cpu_s=("cpu_time", "sum")
    )
    table["share"] = table["total_s"] / table["total_s"].sum()
    table["longest_job"] = longest
    return table.sort_values("total_s", ascending=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", type=Path, default=ROOT / "results" / "library_sim", help="results/<dataset>")
    parser.add_argument("--top", type=int, default=5, help="longest single jobs listed at the end")
    args = parser.parse_args()
    jobs = job_records(args.results / "benchmarks")
    table = rule_table(jobs)
    print(f"{len(jobs)} benchmarked jobs under {args.results / 'benchmarks'}")
    print(f"{'rule':<28}{'jobs':>5}{'total s':>10}{'share':>8}{'mean s':>9}{'max s':>9}{'cpu s':>10}  longest job")
    for rule, row in table.iterrows():
        print(
            f"{rule:<28}{row.jobs:>5d}{row.total_s:>10.1f}{row.share:>8.1%}{row.mean_s:>9.1f}{row.max_s:>9.1f}"
            f"{row.cpu_s:>10.1f}  {row.longest_job}"
        )
    total = jobs["s"].sum()
    span = jobs["end"].max() - (jobs["end"] - jobs["s"]).min()
    print(f"{'all':<28}{len(jobs):>5d}{total:>10.1f}{1:>8.1%}{'':>18}{jobs['cpu_time'].sum():>10.1f}")
    print(f"span of the records (earliest job start to last job end): {span:.0f} s = {span / 60:.1f} min")
    print(f"longest {args.top} jobs:")
    for _, row in jobs.nlargest(args.top, "s").iterrows():
        print(f"  {row.s:>8.1f} s  {row.job}")


if __name__ == "__main__":
    main()
