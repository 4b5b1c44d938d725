# Loaded automatically by `snakemake` from the repository root.
# Print the log of a failed job in the terminal, so errors are seen at once.
show-failed-logs: true
# The greedy scheduler is enough for this DAG and avoids the ILP solver's warnings.
scheduler: greedy
