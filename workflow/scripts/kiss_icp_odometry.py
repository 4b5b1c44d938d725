"""KISS-ICP odometry of every scan of one real-data sequence, written as a TUM trajectory."""

from qcsa.io.registry import open_reader
from qcsa.io.sources import parse_source
from qcsa.io.stream import kiss_icp_trajectory
from qcsa.io.trajectory import write_tum

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
source = parse_source(snakemake.config["source"])  # params.stream holds the keys the result depends on
reader = open_reader(source, snakemake.wildcards.seq, odometry=None)
kiss = source.odometry.kiss_icp
trajectory = kiss_icp_trajectory(reader, kiss.voxel_size_m, kiss.max_range_m, kiss.min_range_m, snakemake.threads)
write_tum(snakemake.output[0], trajectory.stamps, trajectory.poses)
log.info("%s: KISS-ICP odometry of %d scans", reader.source, len(trajectory))
