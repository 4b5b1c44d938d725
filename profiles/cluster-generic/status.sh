#!/usr/bin/env bash
# Fake scheduler, status of job $1: "running" while its process lives, then "success" or "failed" by its exit code.
set -euo pipefail
spool=${FAKE_SCHEDULER_DIR:-.snakemake/fake-scheduler}
job=$1
if [ -f "$spool/$job.exit" ]; then
  if [ "$(cat "$spool/$job.exit")" = 0 ]; then echo success; else echo failed; fi
elif kill -0 "$job" 2> /dev/null; then
  echo running
else
  echo failed  # gone without an exit code
fi
