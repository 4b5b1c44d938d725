# SLURM: snakemake --profile profiles/slurm all   (needs pip install -e '.[slurm]'; make slurm checks it; docs/cluster.md)
# Every job is one sbatch submission with its rule's threads, mem_mb and runtime (minutes); the rules declare
# them from the measured benchmarks. Override one rule with set-resources below or on the command line, e.g.
#   --set-resources score_matrix:mem_mb=16000 --set-resources gate:runtime=120
executor: slurm
jobs: 100
# Results, logs and gate.cache_dir must be on a filesystem the nodes share.
latency-wait: 60
retries: 1
rerun-incomplete: true
show-failed-logs: true
scheduler: greedy
default-resources:
  # Your partition and account, e.g. slurm_partition: cpu; slurm_account: myproject
  mem_mb: 1000
  runtime: 10
# set-resources:
#   kiss_icp_odometry:
#     runtime: 240
