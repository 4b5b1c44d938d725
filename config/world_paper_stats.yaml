# Study world of `snakemake worlds` (workflow/rules/worlds.smk): the default library with routes and odometry
# drift matched to the paper's SNULib *dataset* statistics, never to its results: about 1,250 query groups per
# family over five sequences, about 0.38 reference-positive cluster pairs per query (Table I: TP / R over the
# query groups), odometry-only ATE mean 0.582 m / worst 2.175 m dominated by the longest sequence. Measured on
# these routes (keyframes, reference labels and odometry-only ATE): 1,233 query groups, 431 reference-positive
# cluster pairs (0.350 per query), odometry-only ATE mean 0.579 m / worst 2.174 m (lib05). Merged onto
# config/config.yaml by qcsa.report.claims_worlds.world_run_config (null removes a key).
dataset: world_paper_stats
paper_tables_dir: results/world_paper_stats/paper_tables
simulation:
  route:
    # Fewer returns to earlier junctions and no block laps: SNULib's routes revisit less than the default ones.
    revisit_preference: 0.3
    loop_preference: 0.0
  # lib01-04: the first seeds from 101 up whose 70 m route has >= 20 reference-positive cluster pairs (every LOSO
  # fold has loops to calibrate on); lib05, the long sequence: among seeds 101-108 of the 360 m route, the one whose
  # pooled positive pairs per query come closest to 0.38.
  routes:
    lib01: {seed: 101, length_m: 70.0}
    lib02: {seed: 104, length_m: 70.0}
    lib03: {seed: 110, length_m: 70.0}
    lib04: {seed: 116, length_m: 70.0}
    lib05: {seed: 104, length_m: 360.0}
  odometry:
    # A heading bias that dominates the long sequence's drift (as on SNULib), scaled so that the odometry-only
    # ATE mean over the five sequences is the paper's 0.58 m (0.62 x [0.003, 0.02, 0.06]).
    drift:
      translation_noise_per_m: 0.00186
      yaw_noise_deg: 0.0124
      yaw_bias_deg_per_m: 0.0372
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
