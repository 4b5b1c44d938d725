# Sequences in the standard format, and the dataset's aliasing check.


rule simulate_sequence:
    """Ray-cast one sequence of the embedded library world."""
    output:
        keyframes=f"{RESULTS}/sequences/{{seq}}/keyframes.parquet",
        scans=directory(f"{RESULTS}/sequences/{{seq}}/scans"),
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
        code=code("simulate_sequence.py"),
    log:
        f"{LOGS}/simulate_sequence/{{seq}}.log",
    benchmark:
        f"{BENCHMARKS}/simulate_sequence/{{seq}}.tsv"
    message:
        "--- Simulating sequence {wildcards.seq}."
    script:
        "../scripts/simulate_sequence.py"


rule measure_aliasing:
    """ScanContext top-1 on one sequence: how often a look-alike place wins."""
    input:
        keyframes=f"{RESULTS}/sequences/{{seq}}/keyframes.parquet",
        scans=f"{RESULTS}/sequences/{{seq}}/scans",
    output:
        f"{RESULTS}/aliasing/{{seq}}.json",
    params:
        aliasing=config["aliasing"],
        exclusion=config["retrieval"]["exclusion_frames"],
        height_offset_m=config["simulation"]["lidar"]["mount_height_m"],
        code=code("measure_aliasing.py"),
    log:
        f"{LOGS}/measure_aliasing/{{seq}}.log",
    message:
        "--- Measuring ScanContext aliasing on {wildcards.seq}."
    script:
        "../scripts/measure_aliasing.py"
