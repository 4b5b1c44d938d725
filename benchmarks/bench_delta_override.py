"""Wall time of a delta override after a finished run (issue 16: 0 registrations, target <= 30 s).

In a working directory where ``snakemake -j2 all`` has finished, this runs, one after the other:

1. a dry run of ``all --config qcsa='{delta: D}'``: the jobs the override plans, per rule;
2. the override itself, timed (wall seconds, from the start of the command to its end: the DAG is built
   inside it), and the registrations it made (the gate logs' "newly registered" counters of the jobs it ran);
3. ``all`` again with the configured delta, timed: the jobs that bring the tables back.

D must lie within the configured deltas (main and ``sweeps.delta``) for the gate to have registered every
pair already (the QCSA proposals are made at the loosest one). The tracked tables are rewritten by step 2 and
restored by step 3; step 3 therefore ends with the committed tables again.

    .venv/bin/python benchmarks/bench_delta_override.py [--workdir .] [--delta 0.25] [--cores 2] [configfile ...]
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
NEWLY_REGISTERED = re.compile(r"newly registered (\d+)")


def snakemake(workdir: Path, cores: int, configfiles: list[str], *args: str) -> tuple[float, str]:
    """Run Snakemake in ``workdir``; its wall seconds and output. Exits on failure."""
    command = [sys.executable, "-m", "snakemake", f"-j{cores}", "--snakefile", str(ROOT / "Snakefile"),
               "--directory", str(workdir), *args]  # fmt: skip
    if configfiles:
        command += ["--configfile", *configfiles]
    start = time.perf_counter()
    result = subprocess.run(command, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if result.returncode != 0:
        sys.exit(f"{' '.join(command)} failed:\n{result.stdout[-3000:]}{result.stderr[-3000:]}")
    return elapsed, result.stdout + result.stderr


def planned_jobs(output: str) -> dict[str, int]:
    """Rule -> job count of a Snakemake "Job stats" block (empty when nothing is to be done)."""
    jobs, lines = {}, output.splitlines()
    if "Job stats:" not in lines:
        return jobs
    for line in lines[lines.index("Job stats:") + 3:]:
        parts = line.split()
        if len(parts) != 2 or not parts[1].isdigit() or parts[0] == "total":
            break
        jobs[parts[0]] = int(parts[1])
    return jobs


def registrations_since(workdir: Path, start: float) -> int:
    """Pairs newly registered by the gate jobs whose logs were written after ``start`` (epoch seconds)."""
    total = 0
    for log in (workdir / "logs").rglob("*gate*/**/*.log"):
        if log.stat().st_mtime >= start:
            total += sum(int(n) for n in NEWLY_REGISTERED.findall(log.read_text()))
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("configfiles", nargs="*", help="config overlays of the finished run (none: the default)")
    parser.add_argument("--workdir", type=Path, default=Path("."), help="the finished run's working directory")
    parser.add_argument("--delta", type=float, default=0.25, help="the overriding delta (a configured one)")
    parser.add_argument("--cores", type=int, default=2)
    args = parser.parse_args()
    workdir, override = args.workdir.resolve(), ["--config", f"qcsa={{delta: {args.delta}}}"]

    _, output = snakemake(workdir, args.cores, args.configfiles, "-n", "all")
    if planned_jobs(output):
        sys.exit(f"{workdir}: `all` is not finished (it plans {planned_jobs(output)}); run it first")
    _, output = snakemake(workdir, args.cores, args.configfiles, "-n", "all", *override)
    jobs = planned_jobs(output)
    jobs.pop("all", None)
    print(f"delta {args.delta} plans {sum(jobs.values())} jobs besides all:")
    for rule, count in sorted(jobs.items(), key=lambda item: -item[1]):
        print(f"  {rule:28s} {count:4d}")

    started = time.time()
    override_s, _ = snakemake(workdir, args.cores, args.configfiles, "all", *override)
    registered = registrations_since(workdir, started)
    restore_s, _ = snakemake(workdir, args.cores, args.configfiles, "all")
    print(f"override all --config qcsa='{{delta: {args.delta}}}': {override_s:.1f} s wall, {registered} new "
          f"registrations (target <= 30 s, 0)")
    print(f"back to the configured delta (all): {restore_s:.1f} s wall")


if __name__ == "__main__":
    main()
