# Tiny overlay for the end-to-end test: two short sequences in a small world
# with a coarse LiDAR. Use with --configfile config/test.yaml.
dataset: library_test
sequences: [t01, t02]
training_sequences: []
simulation:
  world:
    n_rows: 6
    bays_per_segment: [5, 7]
  lidar:
    beams: 32
    columns: 512
  routes:
    t01: {seed: 11, length_m: 60.0}
    t02: {seed: 12, length_m: 70.0}
