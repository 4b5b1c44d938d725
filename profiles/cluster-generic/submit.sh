#!/usr/bin/env bash
# Fake scheduler, submit: run the job script ($1) in the background and print its job id (the process id).
# The exit status is written beside the job's log for status.sh. Jobs live in $FAKE_SCHEDULER_DIR.
set -euo pipefail
spool=${FAKE_SCHEDULER_DIR:-.snakemake/fake-scheduler}
mkdir -p "$spool"
spool=$(cd "$spool" && pwd)
script=$1
nohup bash -c 'bash "$1" > "$2/$$.log" 2>&1; echo $? > "$2/$$.exit"' fake-job "$script" "$spool" \
  > /dev/null 2>&1 &
echo $!
