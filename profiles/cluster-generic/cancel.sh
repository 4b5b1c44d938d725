#!/usr/bin/env bash
# Fake scheduler, cancel: end the given jobs (process ids printed by submit.sh).
for job in "$@"; do kill "$job" 2> /dev/null || true; done
