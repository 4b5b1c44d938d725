# Study world of `snakemake worlds` (workflow/rules/worlds.smk): the default world and routes with the revisit
# difficulty of a real LiDAR survey of a library (a Clearpath Jackal with an Ouster OS1, as for SNULib): each pass
# is driven a little differently, the sensor is noisier, people and book carts stand elsewhere on every pass,
# and books and furniture differ between sequences (recorded on different days). Every distribution is stated
# next to its key. Merged onto config/config.yaml by qcsa.report.claims_worlds.world_run_config (null removes a key).
dataset: world_realistic_revisits
paper_tables_dir: results/world_realistic_revisits/paper_tables
simulation:
  world:
    changes:
      # Each book run is absent with chance 0.05 (borrowed or reshelved elsewhere between recording days) ...
      p_run_removed: 0.05
      # ... or, with chance 0.10, pushed in or pulled out by U(-5, 5) cm (clipped to the shelf).
      p_run_moved: 0.10
      run_move_m: 0.05
      # Each table, cart and box stack stands at a new uniform place off the drive lines with chance 0.3.
      p_object_moved: 0.3
    dynamic:
      # 20 people (0.35-0.5 m x 0.2-0.3 m x 1.5-1.9 m) and 6 book carts (0.7-0.9 m x 0.35-0.45 m x 0.9-1.0 m) per
      # minute, uniform along the lanes, their near side 0.4-0.9 m from the lane centre line (the robot's path
      # stays within 0.3 m of it with the lateral offset below), redrawn every 60 s: about one person per 35 m of
      # lane, standing elsewhere on the next pass.
      n_people: 20
      n_carts: 6
      lane_gap_m: [0.4, 0.9]
      epoch_s: 60.0
  lidar:
    # OS1 range precision (1 sigma about 3 cm indoors) and 5 % missing returns (dark spines, glossy covers).
    range_noise_m: 0.03
    dropout_rate: 0.05
  route:
    # Lateral offset N(0, 0.10 m), smooth over 3 m of path (a teleoperated robot in a 1.4 m aisle).
    lateral_offset_sigma_m: 0.10
    # Heading N(0, 3 deg) relative to the lane, smooth over 2 m of path: passes differ by about 4 deg (1 sigma).
    heading_jitter_sigma_deg: 3.0
    heading_jitter_correlation_m: 2.0
# Handcrafted families only (the learned ones need training and would take the study past its hour).
descriptors: {overlap_transformer: null, logg3d_net: null, minkloc3d_v2: null}
training_sequences: []
weights_training: {training: {overlap_transformer: null, logg3d_net: null, minkloc3d_v2: null}}
# Shorter sweeps: two deltas (the loosest is the main 0.3, so the delta sweep registers no extra pair) and two
# horizons keep Table III's claims testable.
sweeps: {delta: [0.2, 0.3], horizon: [[5, 7], [5, 11]]}
runtime: {repeats: 1}
# No Table VI: the bridge world is the same for every study world, and the study asks about the library's claims.
transfer: null
