# Tiny overlay for the end-to-end test: two short sequences in a small world
# with a coarse LiDAR. Use with --configfile config/test.yaml.
dataset: library_test
# Keep the tracked paper_tables/ for the default run.
paper_tables_dir: results/library_test/paper_tables
sequences: [t01, t02]
# One short training route (in the training world) for the learned families.
training_sequences: [tt01]
simulation:
  world:
    n_rows: 6
    bays_per_segment: [5, 7]
  lidar:
    beams: 32
    columns: 512
  # t01, t02: the first seeds from 11 up (distinct) whose keyframes have >= 15 reference loop pairs on the default
  # world's revisits, so every LOSO fold has loops to calibrate on (tools/route_statistics.py --configfile
  # config/test.yaml --length 60 --seeds 11-30: t01 seed 13, 41 loop pairs; --length 70: t02 seed 14, 16);
  # tt01 (training) the first seed left.
  routes:
    t01: {seed: 13, length_m: 60.0}
    t02: {seed: 14, length_m: 70.0}
    tt01: {seed: 11, length_m: 30.0}
# Two of the seven families end to end (the aliasing descriptor, handcrafted, and one learned family trained
# here): every rule runs, with 101 jobs (three families: 123). Each family has its own unit tests
# (tests/test_descriptors_*, test_learned_*).
run_descriptors: [scan_context_pp, minkloc3d_v2]
# The learned families on tiny inputs with a 2-step training budget (weights: null, also for a family whose
# default loads a shipped checkpoint: the tests exercise the in-pipeline training).
descriptors:
  overlap_transformer:
    params: {weights: null, width: 90, batch_size: 32, training: {steps: 2, positives: 2, negatives: 2}}
  logg3d_net:
    params: {weights: null, voxel_m: 2.0, batch_size: 32, training: {steps: 2}}
  minkloc3d_v2:
    params: {weights: null, n_points: 128, batch_size: 32, training: {steps: 2, places: 2}}
# Two values per sweep keep the job count small (the default has five deltas and three horizons).
sweeps:
  delta: [0.25, 0.3]
  horizon: [[5, 7], [5, 11]]
# A 100 m bridge of five 20 m spans; the four sequences (the default names: mappings merge) drive 70-85 m.
# Three of the seven robust back ends: the paper's, one GNC and PCM (9 jobs instead of 21).
robust_backends:
  backends: [gaussian, gnc_tls, pcm]
transfer:
  world: {length_m: 100.0, span_length_m: 20.0, n_signs: 2, n_gantries: 1, n_landmarks: 1}
  # One evaluation (the default has four), so only bridge01 and bridge02 are simulated.
  pairs: [[bridge01, bridge02]]
  routes:
    bridge01: {start_m: 5.0, length_m: 80.0, vehicles: 3, parked_vehicles: 0}
    bridge02: {start_m: 10.0, length_m: 75.0, vehicles: 4, parked_vehicles: 1}
    bridge03: {start_m: 5.0, length_m: 85.0, vehicles: 2, parked_vehicles: 0}
    bridge04: {start_m: 15.0, length_m: 70.0, vehicles: 3, parked_vehicles: 1}
# MapClosures on 30-70 m routes: 5 m local maps give each route 6-14 maps (it compares a map only with maps at
# least 4 earlier), and 0.15 m cells closures above the threshold in the small test world (one on t01, three on
# t02; none at config.yaml's 0.2 m), so that its gate and factor rules have rows; the threshold is config.yaml's.
map_closures:
  local_map_length_m: 5.0
  density_map_resolution_m: 0.15
# The gate timing on a uniform sample of 40 pairs per family (the default 300 would time all ~150 of each
# family here, 13 s of every test run's one-at-a-time job), so the sampled path of the default run is the one run.
runtime:
  gate_sample_pairs: 40
