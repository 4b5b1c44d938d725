# Sequences in the standard format.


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

