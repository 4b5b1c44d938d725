# Any batch scheduler through shell commands: snakemake --profile profiles/cluster-generic all
# (snakemake-executor-plugin-cluster-generic, installed with the test extra). The commands below are this
# folder's fake scheduler (Snakemake finds them relative to the profile; jobs run in the background on this
# machine; tests/workflow/test_cluster_generic.py);
# for a real scheduler put its submit / status / cancel commands here, e.g.
#   cluster-generic-submit-cmd: "qsub -l mem={resources.mem_mb}mb,walltime={resources.runtime}:00 -pe smp {threads}"
executor: cluster-generic
cluster-generic-submit-cmd: "submit.sh"
cluster-generic-status-cmd: "status.sh"
cluster-generic-cancel-cmd: "cancel.sh"
jobs: 2
latency-wait: 30
rerun-incomplete: true
show-failed-logs: true
scheduler: greedy
