# Loaded automatically by `snakemake` from the repository root.
# Print the log of a failed job in the terminal, so errors are seen at once.
show-failed-logs: true
# The greedy scheduler is enough for this DAG and avoids the ILP solver's warnings.
scheduler: greedy
# After an interruption (Ctrl-C, a killed job) rerun the jobs whose outputs are flagged incomplete
# instead of refusing to start.
rerun-incomplete: true
