# Sequences in the standard format.
# Simulated: ray-cast from the embedded world. Real data (source.kind kitti, mulran, helipr, rosbag):
# odometry from the configured pose file or KISS-ICP on every scan, then keyframes and scans imported.

# SOURCE and odometry_file are in inputs.smk, min_keyframes in common.smk.

from qcsa.io.registry import source_manifest
from qcsa.io.sources import parse_source, stream_settings

if SOURCE["kind"] == "simulated":

    rule simulate_sequence:
        """Ray-cast one sequence of the embedded library world."""
        output:
            keyframes=f"{RESULTS}/sequences/{{seq}}/keyframes.parquet",
            scans=directory(f"{RESULTS}/sequences/{{seq}}/scans"),
        log:
            f"{LOGS}/simulate_sequence/{{seq}}.log",
        benchmark:
            f"{BENCHMARKS}/simulate_sequence/{{seq}}.tsv"
        conda:
            "../envs/qcsa.yaml"
        threads: 1
        resources:
            mem_mb=1000,
            runtime=10,
        params:
            world=config["simulation"]["world"],
            world_seed=lambda wc: (
                config["simulation"]["world"]["seed"]
                if wc.seq in SEQUENCES
                else config["simulation"]["training_world_seed"]
            ),
            lidar=config["simulation"]["lidar"],
            route=config["simulation"]["route"],
            route_spec=lambda wc: config["simulation"]["routes"][wc.seq],
            odometry=config["simulation"]["odometry"],
            keyframes=config["keyframes"],
            min_keyframes=min_keyframes,
            code=code("simulate_sequence.py"),
        script:
            "../scripts/simulate_sequence.py"

else:

    rule kiss_icp_odometry:
        """KISS-ICP odometry of every scan of one real-data sequence (before keyframe selection)."""
        output:
            f"{RESULTS}/odometry/{{seq}}.tum",
        log:
            f"{LOGS}/kiss_icp_odometry/{{seq}}.log",
        benchmark:
            f"{BENCHMARKS}/kiss_icp_odometry/{{seq}}.tsv"
        conda:
            "../envs/qcsa.yaml"
        threads: 2
        resources:
            mem_mb=4000,
            runtime=120,
        params:
            # What the result depends on (the script reads the whole source section from the config).
            stream=stream_settings(SOURCE),
            # Sizes and modification times of the raw files (qcsa.io.registry.source_manifest): editing or
            # replacing a scan or stamp file reruns KISS-ICP and everything after it.
            raw_files=lambda wc: source_manifest(parse_source(SOURCE), wc.seq),
            code=code("kiss_icp_odometry.py"),
        script:
            "../scripts/kiss_icp_odometry.py"

    rule import_sequence:
        """Keyframes and their scans of one real-data sequence, with reference and odometry poses."""
        input:
            odometry=odometry_file,
        output:
            keyframes=f"{RESULTS}/sequences/{{seq}}/keyframes.parquet",
            scans=directory(f"{RESULTS}/sequences/{{seq}}/scans"),
        log:
            f"{LOGS}/import_sequence/{{seq}}.log",
        benchmark:
            f"{BENCHMARKS}/import_sequence/{{seq}}.tsv"
        conda:
            "../envs/qcsa.yaml"
        threads: 1
        resources:
            mem_mb=4000,
            runtime=60,
        params:
            source=SOURCE,
            odometry_format=lambda wc: (
                "tum" if SOURCE["odometry"]["kind"] == "kiss_icp" else SOURCE["odometry"]["format"]
            ),
            keyframes=config["keyframes"],
            min_keyframes=min_keyframes,
            # Sizes and modification times of the raw files (qcsa.io.registry.source_manifest): editing or
            # replacing a scan, stamp, calibration or pose file reruns the import and everything after it.
            raw_files=lambda wc: source_manifest(parse_source(SOURCE), wc.seq),
            code=code("import_sequence.py"),
        script:
            "../scripts/import_sequence.py"
