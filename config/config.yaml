# Default configuration: the embedded synthetic library dataset at the paper's
# operating point (Kim et al., "Query-Calibrated Segmental Admission ...").
# Every key is required; the typed model in src/qcsa/config.py checks types and
# ranges before any job runs. Override single values from the command line, e.g.
#   snakemake -j2 all --config qcsa='{delta: 0.2}'
# or overlay a file with --configfile (mappings merge, lists are replaced).

# Name of the dataset; every derived file goes under results/<dataset>/.
dataset: library_sim
# Where the LaTeX tables of the paper are written (tracked in git).
paper_tables_dir: paper_tables

# Where the sequences come from. "simulated" = the embedded library world below.
source:
  kind: simulated

# Evaluation sequences (SNULib has five). A list: an overlay replaces it whole.
sequences: [lib01, lib02, lib03, lib04, lib05]
# Training sequences for the learned descriptors: other routes in another world
# of the same family; never used for evaluation or calibration.
training_sequences: [train01, train02, train03]

simulation:
  # The library-stacks world (all lengths in metres). Rows of double-sided
  # shelving run along x, split into segments by cross corridors.
  world:
    # Seed of every random choice in the evaluation world (books, objects, heights).
    seed: 7
    # Number of double-sided shelf rows (aisles lie between them).
    n_rows: 12
    # Bays per row segment; unequal lengths break the room's 180° symmetry.
    bays_per_segment: [9, 12, 15]
    # Width of one shelf bay along the row.
    bay_width_m: 1.0
    # Free width of an aisle between two rows.
    aisle_width_m: 1.4
    # Width of the cross corridors between row segments.
    cross_corridor_m: 2.4
    # Width of the corridor between the rows and the walls.
    perimeter_m: 3.0
    # Nominal height of a shelf unit.
    unit_height_m: 2.2
    # Number of book levels per unit (a board under each level and one on top).
    shelf_levels: 6
    # Depth of one shelf side (a row is two sides plus a back panel).
    shelf_depth_m: 0.30
    # Thickness of the back panel between the two sides of a row.
    back_panel_m: 0.02
    # Thickness of shelf boards, uprights, furniture legs and table tops, metres.
    member_thickness_m: 0.02
    # Ceiling height.
    ceiling_m: 3.2
    # Distinct book arrangements, each used by equally many bay faces (1 = every face alike; >= the number of
    # bay faces, 864 here, = every face its own books, as in a real library).
    n_book_templates: 1000
    # Book spine width range [min, max], metres.
    book_width_m: [0.02, 0.06]
    # Book height range as a fraction [min, max] of the clear height of a shelf level.
    book_height_fraction: [0.4, 0.98]
    # Books per run [min, max]: a run (a series, a subject section) shares height, depth and recess.
    book_run_length: [5, 30]
    # Height of each book within its run varies by +- this fraction of the clear height.
    book_height_jitter: 0.05
    # Book depth range [min, max] from the spine into the shelf, metres.
    book_depth_m: [0.15, 0.27]
    # Chance a book of the template is missing in a given bay.
    p_book_missing: 0.05
    # Chance per shelf level and bay face of an empty run (shelves are not full).
    p_gap_run: 0.3
    # Length range [min, max] of such an empty run, metres.
    gap_run_m: [0.2, 0.8]
    # Maximum random recess of a run of books behind the shelf front.
    book_setback_m: 0.06
    # Chance per row segment that its units are taller or shorter than nominal (libraries mix unit sizes).
    p_unit_tall: 0.5
    # Height change of such a taller/shorter unit.
    unit_height_jitter_m: 0.4
    # Free half-width kept around every drive line (objects never come closer), metres.
    drive_clearance_m: 0.55
    # Carts, chairs, tables and box stacks placed off the drive lines.
    n_objects: 20
    # Object footprint side length range [min, max], metres.
    object_footprint_m: [0.4, 0.9]
    # Object height range [min, max], metres.
    object_height_m: [0.4, 1.1]
    # Tall unique kiosks or cabinets (each makes its neighbourhood less ambiguous).
    n_landmarks: 0
    # Landmark footprint side length range [min, max], metres.
    landmark_footprint_m: [0.6, 0.9]
    # Landmark height range [min, max], metres.
    landmark_height_m: [1.5, 2.6]
    # Boxes lying on top of the units, per row.
    top_items_per_row: 2
    # Side length and height range [min, max] of the boxes on top of the units, metres.
    top_item_size_m: [0.15, 0.45]
    # Boxes and cabinets against the walls.
    wall_features: 10
    # Length range [min, max] of a wall feature along its wall, metres.
    wall_feature_length_m: [0.6, 2.0]
    # Depth range [min, max] of a wall feature out from its wall, metres.
    wall_feature_depth_m: [0.3, 0.8]
    # Height range [min, max] of a wall feature, metres.
    wall_feature_height_m: [0.8, 2.4]
    # Light fittings, ducts and signs hanging from the ceiling at irregular positions.
    n_ceiling_fixtures: 500
    # Length range [min, max] of a ceiling fixture (along x or y), metres.
    ceiling_fixture_length_m: [0.6, 2.4]
    # Width range [min, max] of a ceiling fixture, metres.
    ceiling_fixture_width_m: [0.15, 0.6]
    # How far a fixture hangs below the ceiling, range [min, max], metres.
    ceiling_fixture_drop_m: [0.05, 0.15]
    # Books and objects that differ between sequences, drawn from each sequence's route seed (the world seed keeps
    # the rest): real sequences of a library are recorded on different days, between which books are borrowed and
    # reshelved and furniture is moved (all 0 = every sequence sees the same static world: config/world_ideal_repeats.yaml).
    changes:
      # Chance per book run (a series sharing height, depth and recess) that it is absent in a sequence: borrowed or
      # reshelved elsewhere between recording days (about one run in twenty).
      p_run_removed: 0.05
      # Chance per remaining book run that it is pushed in or pulled out in a sequence (readers put books back
      # unevenly; one run in ten).
      p_run_moved: 0.10
      # Such a run moves by U(-this, +this) metres along the shelf depth, clipped to the shelf.
      run_move_m: 0.05
      # Chance per object (table, cart, box stack) that it stands elsewhere in a sequence (a new place off the
      # drive lines, drawn like the original one): chairs, tables and carts are moved between days.
      p_object_moved: 0.3
    # People and book carts beside the drive lanes: a box each, kept apart from the lane centre lines (the robot
    # never drives through them), redrawn from the route seed every epoch_s seconds of a sequence, so they stand
    # elsewhere when the robot passes again. Cast with the world at scan time (0 people and 0 carts = none).
    dynamic:
      # People per epoch: 20 uniform along the lanes is about one person per 35 m of lane, a quiet library during
      # opening hours.
      n_people: 20
      # Person size along the lane [min, max] (shoulder width of someone browsing a shelf), metres.
      person_length_m: [0.35, 0.5]
      # Person size across the lane [min, max] (body depth), metres.
      person_width_m: [0.2, 0.3]
      # Person height [min, max], metres.
      person_height_m: [1.5, 1.9]
      # Book carts per epoch (two shelves on four legs): staff reshelving in several aisles at once.
      n_carts: 6
      # Cart length along the lane [min, max], metres.
      cart_length_m: [0.7, 0.9]
      # Cart width across the lane [min, max], metres.
      cart_width_m: [0.35, 0.45]
      # Cart height [min, max], metres.
      cart_height_m: [0.9, 1.0]
      # Gap between the lane centre line and the near side of a person or cart [min, max], metres (min: the
      # clearance; it must exceed the route's largest lateral offset and corner cut: the robot's path stays
      # within about 0.3 m of the centre line with the lateral offset below).
      lane_gap_m: [0.4, 0.9]
      # People and carts are redrawn every this many seconds of a sequence (a minute: browsing at one shelf).
      epoch_s: 60.0
  # World seed for the training sequences (same family, different instance).
  training_world_seed: 1007
  # A spinning OS1-like LiDAR, cast against the world mesh with Open3D.
  lidar:
    # Vertical beams (64 by default; 128 for an OS1-128 pattern).
    beams: 64
    # Azimuth columns per revolution.
    columns: 1024
    # Uniform beam elevations between these angles, degrees.
    vertical_fov_deg: [-22.5, 22.5]
    # Returns closer than this are dropped, metres.
    min_range_m: 0.5
    # Returns farther than this are dropped, metres.
    max_range_m: 50.0
    # Gaussian range noise (1 sigma), metres: an Ouster OS1's range precision, about 3 cm at indoor ranges.
    range_noise_m: 0.03
    # Random fraction of returns dropped: 5 % missing returns (dark book spines, glossy covers, glass).
    dropout_rate: 0.05
    # Sensor height above the floor, metres.
    mount_height_m: 0.8
  # How robot routes are drawn through the aisles.
  route:
    # Mean driving speed, m/s (sets the keyframe time stamps).
    speed_mps: 1.0
    # Relative amplitude of the smooth random speed profile: speed stays within speed_mps * (1 +- this), unitless, < 1.
    speed_variation: 0.2
    # Correlation length (Gaussian kernel sigma) of the speed profile, metres of path.
    speed_correlation_m: 5.0
    # Spacing of the dense reference trajectory, metres.
    sample_spacing_m: 0.02
    # Corners are rounded with a moving average over this length, metres.
    corner_smoothing_m: 1.0
    # Smooth random lateral offset from the lane centre (1 sigma), metres: a teleoperated robot in a 1.4 m aisle
    # keeps within about 0.3 m of its middle, differently on every pass.
    lateral_offset_sigma_m: 0.10
    # Correlation length (Gaussian kernel sigma) of that offset, metres of path.
    lateral_offset_correlation_m: 3.0
    # Smooth random yaw of the sensor relative to the direction of travel (1 sigma), degrees (0: the sensor always
    # faces along the path). A driven robot wobbles around the lane direction and turns differently on each pass,
    # so revisits differ in heading as well as in lateral offset: 3 deg, two passes about 4 deg apart (1 sigma).
    heading_jitter_sigma_deg: 3.0
    # Correlation length (Gaussian kernel sigma) of that yaw, metres of path.
    heading_jitter_correlation_m: 2.0
    # Chance to continue into an aisle rather than along a corridor at a junction.
    aisle_preference: 0.6
    # Chance per junction, while wandering, to head back to an earlier junction along the shortest lane path (makes
    # revisits): 0.3, so that the routes revisit about as much as SNULib's (reference-positive cluster pairs per
    # query group near the paper's 0.38, its Table I TP / R).
    revisit_preference: 0.3
    # Chance per junction, while wandering, to drive laps around a block of shelving (a mapping robot closing
    # loops): 0, SNULib's routes survey the stacks without block laps.
    loop_preference: 0.0
    # Laps driven around such a block, each in the same direction.
    loop_laps: 2
    # Length range [min, max] of one lap, metres.
    loop_length_m: [35.0, 60.0]
  # Route per sequence: seed and length_m (metres). Lengths and seeds follow SNULib's dataset statistics (paper
  # Sec. IV: five sequences, about 1,250 query groups, one long sequence that dominates the drift), picked on poses
  # and reference labels alone (tools/route_statistics.py; no scan, descriptor or admission result): lib01-04 are
  # the first seeds from 101 up whose 70 m route has >= 20 reference-positive cluster pairs (every LOSO fold has
  # loops to calibrate on); lib05, the long sequence, is the seed among 101-108 of the 360 m route whose pooled
  # positive cluster pairs per query group come closest to the paper's 0.38 (Table I: TP / R). Measured: 1,228 query
  # groups, 478 positive cluster pairs (0.389 per query group). config/world_ideal_repeats.yaml keeps the former
  # routes.
  routes:
    lib01: {seed: 101, length_m: 70.0}
    lib02: {seed: 104, length_m: 70.0}
    lib03: {seed: 110, length_m: 70.0}
    lib04: {seed: 116, length_m: 70.0}
    lib05: {seed: 108, length_m: 360.0}
    train01: {seed: 201, length_m: 150.0}
    train02: {seed: 202, length_m: 150.0}
    train03: {seed: 203, length_m: 150.0}
  # Odometry the robot itself has (the odo_* poses).
  odometry:
    # "drift" = integrated noisy keyframe motion (default); "kiss_icp" = KISS-ICP on a 10 Hz scan stream.
    kind: drift
    # Drift model: a heading bias that dominates the long sequence's drift (as on SNULib), in the proportions
    # [0.003, 0.02, 0.06] scaled by 0.708 so that the odometry-only ATE mean over lib01-05 is the paper's 0.582 m
    # (tools/route_statistics.py: 0.197, 0.254, 0.203, 0.164, 2.092 m; mean 0.582, worst 2.092 m vs the paper's
    # 2.175 m).
    drift:
      # Translation noise (1 sigma) per metre travelled, along both axes.
      translation_noise_per_m: 0.002124
      # Yaw noise per keyframe step (1 sigma), degrees.
      yaw_noise_deg: 0.01416
      # Magnitude of the per-sequence yaw bias, degrees per metre (random sign).
      yaw_bias_deg_per_m: 0.04248
    # KISS-ICP odometry (pip kiss-icp) on a dense simulated scan stream.
    kiss_icp:
      # Frame spacing of the odometry stream (0.1 m = 10 Hz at 1 m/s).
      frame_spacing_m: 0.1
      # Largest yaw change between stream frames, degrees (30 deg/s at 10 Hz).
      max_yaw_step_deg: 3.0
      # KISS-ICP map voxel size, metres.
      voxel_size_m: 0.5
      # KISS-ICP maximum range, metres.
      max_range_m: 50.0
      # KISS-ICP minimum range, metres.
      min_range_m: 0.5

# Motion-based keyframe selection: a new keyframe after this much motion.
keyframes:
  # Translation since the last keyframe, metres.
  min_translation_m: 0.5
  # Or rotation since the last keyframe, degrees.
  min_rotation_deg: 20.0

# Reference labels (paper Sec. IV-B).
labels:
  # A reference loop pair is horizontally closer than this, metres.
  loop_max_distance_m: 0.5
  # ... with a relative SO(3) rotation below this, degrees.
  loop_max_rotation_deg: 12.0
  # ... at least this far apart in time, seconds.
  loop_min_time_gap_s: 30.0
  # ... and at least this far apart along the path, metres.
  loop_min_path_gap_m: 3.0
  # Keyframes are grouped into motion clusters of this path length, metres.
  cluster_size_m: 0.25
  # A candidate segment overlaps a reference segment with at least this many matched cluster pairs.
  overlap_min_pairs: 5
  # ... allowing gaps of up to this many clusters between matches.
  overlap_max_gap: 2
  # Hard negatives are reference-negative with |c_q - c_t| greater than this.
  hard_negative_min_cluster_gap: 1

# Retrieval front-end shared by every policy.
retrieval:
  # Candidates per query (top-M).
  top_m: 4
  # Database keyframes must be at least this many frames older than the query.
  exclusion_frames: 25

# How score files are stored (score_matrix; every stage that reads scores).
scores:
  # dense: the N x N score and yaw matrices; paths: only the pairs later stages read (top-M, every candidate-path
  # pair up to the largest horizon of qcsa and sweeps, the null sample below); auto: dense up to
  # dense_max_keyframes keyframes, paths above. Both give the same tables; SeqSLAM runs in the score job for
  # either, and the score-distribution figure draws its curve of every reference loop pair from dense files only.
  storage: auto
  # Largest sequence (keyframes) that auto stores densely (a dense pair of matrices is 8 N^2 bytes).
  dense_max_keyframes: 4000
  # Random valid pairs a "paths" file keeps for the generic null of LLR Stage 1 (at least
  # llr_tests.generic_null_max_samples; all valid pairs when there are fewer).
  null_pairs: 200000
  # Seed of that draw.
  seed: 0

# Retrieval quality, as reported in the dataset and retrieval tables.
aliasing:
  # Descriptor whose top-1 gives the dataset table's aliasing rate (a ScanContext-style check).
  descriptor: scan_context_pp
  # A query has a true revisit if an older keyframe (beyond the exclusion) lies this close, metres.
  revisit_radius_m: 1.0
  # Top-1 farther than this from the query is a wrong, look-alike place, metres.
  wrong_far_m: 5.0

# The entries of descriptors below that the DAG runs, in this order (null: all of them); a list replaces it whole,
# e.g. --config run_descriptors='[scan_context_pp, minkloc3d_v2]' for a quick run of two families.
run_descriptors: null

# Global descriptors: name -> {kind, params}. kind is a built-in (scan_context_pp,
# lidar_iris, ndt_map_code, ring_pp; learned: overlap_transformer, logg3d_net,
# minkloc3d_v2) or "package.module:Class" for your own
# qcsa.descriptors.Descriptor subclass (see README, "Adding a descriptor"); params
# are the constructor's keyword arguments, all required. Indoor re-tuning against
# the official outdoor values is marked "indoor": the embedded library's ranges are
# mostly below 20 m and its ceiling is 3.2 m above the floor.
descriptors:
  # ScanContext++ (qcsa.descriptors.scan_context_pp); default: the C++ polar context.
  scan_context_pp:
    # Built-in family name.
    kind: scan_context_pp
    # Constructor arguments.
    params:
      # "polar" (PC, the de-facto reference) or "cartesian" (the T-RO Cartesian context).
      context: polar
      # Polar rings.
      rings: 20
      # Polar sectors (6 degrees each).
      sectors: 60
      # Polar radius, metres (indoor: 20 m instead of 80 m, 1 m rings).
      max_radius_m: 20.0
      # Cartesian rows along x.
      cart_rows: 40
      # Cartesian columns along y (circularly shifted laterally).
      cart_cols: 40
      # Cartesian half-extent along x, metres (indoor: 20 m instead of 100 m).
      cart_x_max_m: 20.0
      # Cartesian half-extent along y, metres (indoor: 20 m instead of 40 m).
      cart_y_max_m: 20.0
      # Shift search: +-round(0.5 * ratio * columns) around the sector-key alignment (C++ 0.1; 1.0 = all shifts).
      search_ratio: 0.1
      # Archived variants per database scan (1 = none; polar: root shifts, cartesian: +180 deg).
      augment: 1
      # Root-shift length of the polar augmentation, metres (T-RO 2 m).
      shift_m: 2.0
      # Added to the sensor-frame z so heights are above the floor (= simulation.lidar.mount_height_m).
      height_offset_m: 0.8
  # LiDAR Iris (qcsa.descriptors.lidar_iris): the official C++ HEAD.
  lidar_iris:
    # Built-in family name.
    kind: lidar_iris
    # Constructor arguments.
    params:
      # Image rows (rings).
      rows: 80
      # Image columns (1 degree each).
      columns: 360
      # Radius of the last ring, metres; farther points go into it (indoor: 20 m, 0.25 m rings, instead of 80 m, 1 m rings).
      max_radius_m: 20.0
      # Added to the sensor-frame z so heights are above the floor (= simulation.lidar.mount_height_m).
      height_offset_m: 0.8
      # Height of the bottom of height band 1, metres above the floor (indoor; official: 5 m below the sensor).
      band_bottom_m: -0.2
      # Height of one of the 8 height bands (bits), metres (indoor: 0.4 m up to the ceiling instead of 1 m).
      band_height_m: 0.4
      # LoG-Gabor scales.
      scales: 4
      # Wavelength of the first scale, pixels (degrees).
      min_wavelength_px: 18.0
      # Wavelength factor between scales.
      wavelength_mult: 1.6
      # LoG-Gabor bandwidth ratio sigma/f0.
      sigma_on_f: 0.75
      # Template bits whose response magnitude is below this are masked.
      mask_threshold: 1.0e-4
      # Hamming distance searched at the phase-correlation shift +- this many columns.
      shift_window: 2
  # NDT-Map-Code (qcsa.descriptors.ndt_map_code): the official KITTI path.
  ndt_map_code:
    # Built-in family name.
    kind: ndt_map_code
    # Constructor arguments.
    params:
      # NDT voxel size, metres.
      cell_m: 1.0
      # Points a voxel needs for a covariance (PCL default).
      min_points: 6
      # Rings.
      rings: 20
      # Sectors (6 degrees each).
      sectors: 60
      # Height layers.
      layers: 6
      # Radius of the outer ring, metres (indoor: 20 m instead of 80 m).
      max_radius_m: 20.0
      # Top of the layers, metres above the floor (indoor: 3 m, below the 3.2 m ceiling, instead of 6 m).
      max_height_m: 3.0
      # Added to the sensor-frame z so heights are above the floor (= simulation.lidar.mount_height_m).
      height_offset_m: 0.8
  # RING++ (qcsa.descriptors.ring_pp): the official evaluation path on the CPU.
  ring_pp:
    # Built-in family name.
    kind: ring_pp
    # Constructor arguments.
    params:
      # "features" (RING++: six LPD-Net feature channels) or "occupancy" (RING).
      bev: features
      # BEV cells per side (= Radon detector bins).
      cells: 120
      # Radon projection angles over 360 degrees (3 degrees each).
      angles: 120
      # BEV half-width, metres (indoor: 20 m, 0.33 m cells, instead of 70 m).
      range_m: 20.0
      # Points at or below this height above the floor are dropped, metres (indoor: the floor).
      ground_m: 0.1
      # Points at or above this height are dropped, metres (indoor: below the 3.2 m ceiling, instead of 10 m).
      max_height_m: 3.0
      # Added to the sensor-frame z so heights are above the floor (= simulation.lidar.mount_height_m).
      height_offset_m: 0.8
      # Nearest neighbours of the point features.
      neighbours: 30
      # One centroid per voxel of this size before the features, metres (0 = duplicates only, as official).
      voxel_m: 0.1
  # OverlapTransformer (qcsa.descriptors.learned): range image -> transformer -> NetVLAD, 256-D, L2 distance.
  overlap_transformer:
    # Built-in family name.
    kind: overlap_transformer
    # Constructor arguments.
    params:
      # Checkpoint file, loaded strictly (released: pretrained_overlap_transformer.pth.tar, KITTI), or null = train on training_sequences (below).
      # Default: the shipped checkpoint (snakemake -j2 train_weights on the weights_training routes; card and curves beside it).
      weights: weights/overlap_transformer.pt
      # Range-image rows (released 64, KITTI HDL-64; = simulation.lidar.beams).
      height: 64
      # Range-image columns (released 900).
      width: 900
      # Top of the projected vertical field of view, degrees (released +3, HDL-64; here the embedded LiDAR's +22.5).
      fov_up_deg: 22.5
      # Bottom of the projected vertical field of view, degrees (released -25; here the embedded LiDAR's -22.5).
      fov_down_deg: -22.5
      # Points at or beyond this range are dropped, metres (released 80; the embedded LiDAR reaches 50).
      max_range_m: 80.0
      # Pixel value = range / this, rounded to uint8 (released 1 m: whole metres, as the PNGs the model was trained on).
      range_unit_m: 1.0
      # Scans per forward pass in the extraction.
      batch_size: 16
      # torch threads of the extraction and training jobs (their rules' threads; Snakemake caps them at --cores).
      threads: 2
      # Training when weights is null (released: KITTI 03-09, Adam 5e-6, 100 epochs on a GPU; here a fixed CPU budget).
      training:
        # Optimiser steps: the fixed training budget (one step = one query with its positives and negatives).
        steps: 40
        # Seed of the initial weights and of the batch draws.
        seed: 0
        # Adam learning rate (released 5e-6; 1e-4 and more collapsed the descriptors in short runs).
        learning_rate: 1.0e-5
        # Adam weight decay (released 0).
        weight_decay: 0.0
        # Positives: reference positions within this distance, metres (released: scan overlap >= 0.3, a broad
        # criterion). Chosen on the held-out routes (weights_training.validation): 3 m / 10 m raised recall@1
        # 0.809 -> 0.862 in 100 steps, 1 m / 5 m lowered it to 0.738 in 150 (weights/README.md).
        positive_m: 3.0
        # Negatives: reference positions farther than this, metres (released: scan overlap below 0.3).
        negative_m: 10.0
        # Positives per query (released 6).
        positives: 6
        # Negatives per query (released 6).
        negatives: 6
        # Triplet margin on squared L2 distances (released 0.5).
        margin: 0.5
  # LoGG3D-Net (qcsa.descriptors.learned): sparse SPVCNN + second-order pooling, 256-D, cosine distance.
  logg3d_net:
    # Built-in family name.
    kind: logg3d_net
    # Constructor arguments.
    params:
      # Checkpoint file, loaded strictly (released: the KITTI / MulRan .pth files), or null = train on training_sequences.
      # Default: the shipped checkpoint (snakemake -j2 --configfile config/weights_logg3d.yaml -- weights/logg3d_net.pt; card and curves beside it).
      weights: weights/logg3d_net.pt
      # Voxel size, metres; features x, y, z and intensity (0: the embedded scans have none). Budget deviation: released 0.10 m, ~12,900 voxels per lib01 scan, 299 ms/scan on 2 threads, i.e. 14 min of extraction over the 2879 library and bridge keyframes of `all`; 0.5 m: ~1,500 voxels, 37 ms/scan, 1.8 min (benchmarks/bench_learned.py --logg3d-voxels).
      voxel_m: 0.5
      # Scans per forward pass in the extraction.
      batch_size: 4
      # torch threads of the extraction and training jobs (their rules' threads; Snakemake caps them at --cores).
      threads: 2
      # Training when weights is null (released: scene quadruplet + point contrastive loss, Adam 1e-3, 50 epochs).
      training:
        # Optimiser steps: the fixed training budget (one step = one quadruplet tuple).
        steps: 20
        # Seed of the initial weights and of the batch draws.
        seed: 0
        # Adam learning rate (released 1e-3).
        learning_rate: 1.0e-3
        # Adam weight decay (released 0).
        weight_decay: 0.0
        # Positives: reference positions within this distance, metres (indoor, = aliasing.revisit_radius_m; released 3 m).
        positive_m: 1.0
        # Negatives: reference positions farther than this, metres (indoor; released 20 m).
        negative_m: 5.0
        # Positives per query (released 2).
        positives: 2
        # Negatives per query (released 2).
        negatives: 2
        # Margin of the query-negative terms on squared L2 distances (released 0.5).
        margin: 0.5
        # Margin of the negative-other-negative terms (released 0.3).
        second_margin: 0.3
  # MinkLoc3Dv2 (qcsa.descriptors.learned): sparse FPN + ECA + GeM on a PointNetVLAD-style submap, 256-D, cosine distance (its training loss ranks by cosine similarity).
  minkloc3d_v2:
    # Built-in family name.
    kind: minkloc3d_v2
    # Constructor arguments.
    params:
      # Checkpoint file, loaded strictly (released: weights/minkloc3dv2_{baseline,refined}.pth), or null = train on training_sequences.
      # Default: the shipped checkpoint (snakemake -j2 train_weights on the weights_training routes; card and curves beside it).
      weights: weights/minkloc3d_v2.pt
      # Points per submap, drawn from the cropped scan (released 4096).
      n_points: 4096
      # Quantisation step of the [-1, 1] submap coordinates (released 0.01).
      quantization: 0.01
      # Seed of the point draw (the same for every scan).
      sample_seed: 0
      # Points farther than this horizontally are cropped, metres (indoor; released submaps: 20 m x 20 m x ~10 m regions of a map).
      crop_radius_m: 20.0
      # Points at or below this sensor-frame z are the ground and removed, metres (indoor: 0.1 m above the floor = -0.8 + 0.1).
      ground_z_m: -0.7
      # Scans per forward pass in the extraction.
      batch_size: 16
      # torch threads of the extraction and training jobs (their rules' threads; Snakemake caps them at --cores).
      threads: 2
      # Training when weights is null (released: truncated smooth AP, batches of 2048, Adam 1e-3, 400 epochs).
      training:
        # Optimiser steps: the fixed training budget (one step = one batch of places).
        steps: 20
        # Seed of the initial weights and of the batch draws.
        seed: 0
        # Adam learning rate (released 1e-3).
        learning_rate: 1.0e-3
        # Adam weight decay (released 1e-4).
        weight_decay: 1.0e-4
        # Positives: reference positions within this distance, metres (indoor, = aliasing.revisit_radius_m; released 10 m).
        positive_m: 1.0
        # Negatives: reference positions farther than this, metres (indoor; released 50 m).
        negative_m: 5.0
        # Places per batch, more than negative_m apart (budget: released batches hold 2048 submaps).
        places: 8
        # Keyframes per place (the anchor and its positives).
        scans_per_place: 2
        # Most similar positives per anchor in the truncated smooth AP (released 4).
        positives_per_query: 4
        # Sigmoid temperature of the smooth rank (released 0.01).
        tau: 0.01

# Training of the shipped checkpoints <weights_dir>/<family>.pt + .json card (snakemake -j2 train_weights, or
# python -m qcsa.descriptors.learned.train_weights <family>; not part of all, see weights/README.md): each learned
# family on its own routes in library worlds other than the evaluation world, early stopping on held-out recall@1.
weights_training:
  # Folder of the checkpoints and cards (tracked; the resume checkpoints go under results/<dataset>/weights_training/).
  weights_dir: weights
  # Worlds: kind (library, the default; or bridge, an outdoor world replacing transfer.world keys, as in
  # config/weights_outdoor.yaml), seed (never the evaluation world's) and the keys each replaces (other layouts).
  worlds:
    wa: {seed: 1007, world: {}}
    wb: {seed: 2007, world: {n_rows: 10, bays_per_segment: [15, 9, 12]}}
    wc: {seed: 3007, world: {n_rows: 14, bays_per_segment: [12, 15, 9]}}
  # Routes: world, seed and length_m (metres), simulated like simulation.routes into
  # results/<dataset>/weights_training/sequences/ (never lib01-05 or train01-03).
  sequences:
    wt01: {world: wa, seed: 401, length_m: 250.0}
    wt02: {world: wa, seed: 402, length_m: 250.0}
    wt03: {world: wa, seed: 451, length_m: 150.0}
    wt04: {world: wb, seed: 404, length_m: 250.0}
    wt05: {world: wc, seed: 405, length_m: 250.0}
    wt06: {world: wb, seed: 452, length_m: 150.0}
    wv01: {world: wb, seed: 403, length_m: 250.0}
    wv02: {world: wc, seed: 406, length_m: 250.0}
  # Held-out routes of the list above (never trained on): recall@1 of within-sequence top-1 retrieval, as the
  # retrieval table computes it (retrieval.exclusion_frames, aliasing.revisit_radius_m), pooled over them (in a
  # bridge world: each later drive queries the earlier ones, positives within transfer.anchors.positive_max_m).
  # The library routes are chosen for their revisit mix: about half of their revisit queries meet the earlier pass
  # in the opposite heading (53 %, 47 %), as on lib01-05 (17-55 %); routes with same-heading revisits only (seeds
  # 451, 452) are too easy to select on (an untrained OverlapTransformer reached recall@1 0.968 on them).
  validation: [wv01, wv02]
  # Two keyframes of one training route are positives only when at least this many keyframes apart (0: any two
  # within the family's positive_m, the shipped runs' setting; the outdoor overlay: retrieval.exclusion_frames).
  positive_min_gap_frames: 0
  # Validation every this many optimiser steps (and at step 0, the untrained network).
  eval_every: 200
  # Stop after this many validations in a row without a new best recall@1; the checkpoint is the best one's.
  patience: 5
  # A resume checkpoint (model, optimiser, random states, step, curves) every this many steps.
  checkpoint_every: 50
  # Per family: keys replacing descriptors.<family>.params.training for this run (steps: the most steps).
  training:
    overlap_transformer: {steps: 20000}
    logg3d_net: {steps: 20000}
    minkloc3d_v2: {steps: 3000}

# QCSA at the paper's main operating point (Sec. IV-B, implementation details).
qcsa:
  # Target hard-negative trigger level delta.
  delta: 0.3
  # Segment horizons h in [n_min, n_max].
  horizon: [5, 11]
  # Database traversal directions s (+1 forward, -1 reverse).
  directions: [1, -1]
  # LLR clipping range [l_min, l_max].
  llr_clip: [-4.0, 4.0]
  # Representative pairs of the selected segment checked by G-ICP.
  representatives: [first, middle, last]
  # After an acceptance, the same motion-cluster pair is suppressed for this many frames.
  suppression_frames: 120
  # Points of the score grid the clipped LLR map is tabulated on (linear interpolation between them).
  kde_grid_points: 512
  # A likelihood fitted from fewer scores than this gives no evidence (nothing triggers; logged).
  kde_min_samples: 10
  # KDE bandwidth floor as a fraction of the pooled score span (guards zero-variance samples; logged).
  kde_min_bandwidth_fraction: 0.01

# LLR ablation stages (Table V).
llr_tests:
  # Fixed Wald boundary: accept when the cumulative LLR reaches this (ln((1-beta)/alpha)).
  accept_llr: 13.8
  # ... reject when it falls to this (ln(beta/(1-alpha))).
  reject_llr: -6.9
  # Pair-level LOSO quantile level gamma (Stage 3).
  pair_quantile_gamma: 0.99
  # The generic non-loop null (Stage 1) is fitted to at most this many reference-negative scores per sequence.
  generic_null_max_samples: 20000
  # Seed of that draw.
  seed: 0

# The shared G-ICP gate.
gate:
  # Registration library: small_gicp (default) or open3d (reference).
  backend: small_gicp
  # Accept when registration fitness is at least this.
  fitness_min: 0.7
  # ... and inlier RMSE at most this, metres.
  rmse_max_m: 0.15
  # Voxel size of the registered clouds, metres. On lib01-05 0.25 m / 1.0 m passes 86 % of true and 14 % of false ScanContext++ Top1 pairs (RING++: 74 % / 12 %; paper: 94 % / 13 %), most passing false pairs being right-place revisits with correct poses; smaller voxels pass more look-alike pairs (0.15 m: 57 %, 0.1 m: 80 % in a look-alike test set).
  voxel_m: 0.25
  # Maximum correspondence distance, metres (with 0.5 m the RMSE cap never binds and look-alike aisles pass).
  max_correspondence_m: 1.0
  # Maximum G-ICP iterations.
  max_iterations: 30
  # Folder of the registration cache kept across runs (not a declared output: --delete-all-output leaves it),
  # relative to results/<dataset>/ unless absolute; null = no cache (every proposed pair registered each run).
  # On a cluster it must be on a filesystem every node shares (docs/cluster.md).
  cache_dir: gate_cache

# SE(2) pose-graph optimisation (GTSAM).
pgo:
  # Odometry between-factor sigma: [metres, degrees].
  odometry_sigma: [0.05, 2.0]
  # Loop-factor sigma: [metres, degrees].
  loop_sigma: [0.10, 5.0]
  # Levenberg-Marquardt budget of nonlinear function evaluations.
  max_evaluations: 30

# Beyond the paper: the same factors under robust back ends (qcsa.pgo.robust_backends; the pgo noise above).
robust_backends:
  # Factor policies studied (MapClosures' two: qcsa.admission.map_closures_factors).
  policies: [qcsa, top1, seqslam, map_closures, map_closures_gicp]
  # Back ends: gaussian (the paper's LM), huber / cauchy / dcs (GTSAM M-estimators on the loop factors),
  # gnc_tls / gnc_gm (GTSAM GncOptimizer), pcm (pairwise-consistency maximum clique, then gaussian).
  backends: [gaussian, huber, cauchy, dcs, gnc_tls, gnc_gm, pcm]
  # Huber threshold k on the whitened loop residual norm (1.345: 95 % efficiency under Gaussian noise).
  huber_k: 1.345
  # Cauchy scale k on the whitened loop residual norm (2.3849: 95 % efficiency).
  cauchy_k: 2.3849
  # DCS Phi (Agarwal et al. 2013 recommend 1).
  dcs_phi: 1.0
  # Chi-square probability of the inlier bounds: GNC's inlier cost threshold and PCM's consistency test.
  inlier_probability: 0.99
  # GNC outer iterations at most (GTSAM's default).
  gnc_max_iterations: 100

# SeqSLAM baseline (Table IV).
seqslam:
  # Sequence length d_s, frames.
  sequence_length: 10
  # Local contrast-enhancement window R, frames: each score is normalised by the mean and sample std of
  # the scores of the same query against the database keyframes within +-R/2 (OpenSeqSLAM).
  contrast_window: 20
  # Slowest trajectory velocity, database keyframes per query keyframe.
  v_min: 0.8
  # Fastest trajectory velocity, database keyframes per query keyframe.
  v_max: 1.2
  # Uniqueness window, frames: a match's SeqSLAM score is its trajectory cost over the best cost whose end
  # lies more than half this window away (OpenSeqSLAM's Rwindow; lower is a more distinctive match).
  uniqueness_window: 10

# Diagnostics beside the paper's metrics (its P/R/FA definitions are unchanged): which factors harm the
# graph, where admissions come from and what decides the worst ATE.
diagnostics:
  # A factor is harmful when its measurement is off the reference relative pose by at least this, metres ...
  harmful_error_m: 1.0
  # ... or at least this, degrees.
  harmful_error_deg: 10.0
  # A false factor within this distance of a true place (reference positions of q and t), metres, is a near miss.
  near_miss_m: 2.0
  # ATE attribution: the ATE with the k factors of largest measurement error removed, for each k.
  removal_counts: [1, 3, 10]
  # ATE attribution: the optimiser's evaluation budget for the "run to convergence" ATE.
  converged_max_evaluations: 1000

# The runtime table (paper Sec. V-F), timed in one thread on one evaluation sequence.
runtime:
  # The timed sequence; null: the evaluation sequence with the highest wrong-far top-1 rate (dataset table).
  sequence: null
  # Timed repeats of the QCSA admission per descriptor family (ms/query: mean and min-max over them).
  repeats: 3
  # Pairs timed per family for the gate cost: a uniform sample (seed 0) of the pairs Top1 and QCSA request on the
  # timed sequence; null times every pair. 300 give the mean registration cost within about 3 % (standard error,
  # per-pair spread ~35 % of the mean on the default run), while timing all ~10,000 pairs took 373 s in one
  # thread at the end of the run.
  gate_sample_pairs: 300

# Sensitivity sweeps (Table III), one parameter at a time around the main point.
sweeps:
  # Values of delta.
  delta: [0.20, 0.25, 0.30, 0.35, 0.40]
  # Horizon ranges [n_min, n_max].
  horizon: [[5, 7], [5, 9], [5, 11]]

# Fixed-transfer validation (paper Sec. V-E, Table VI): a second world family, a long straight bridge (the
# embedded analog of HeLiPR Bridge; qcsa.sim.bridge), driven by four sequences at different times. No key
# here changes a verifier threshold: those come from the library calibration. `transfer: null` skips the study.
transfer:
  # Not set here (= null): the sequences are simulated from world, drive and routes below. A reader section
  # (kind helipr, kitti or mulran: the top-level source keys without odometry) imports recordings instead, named
  # by `sequences:` and paired by `pairs:`; config/helipr.yaml does this for the HeLiPR Bridge sequences.
  # source: null
  # The bridge (metres): x along the deck from 0 to length_m, y across it (centreline 0), road surface z = 0; a
  # river bridge seen with its surroundings (qcsa.sim.bridge, qcsa.sim.bridge_surroundings). HeLiPR's Bridge01-04
  # (arXiv 2309.14590) are drives over a bridge among its "urban cityscapes to high-dynamic freeways"; its
  # place-recognition code groups Bridge01 with 04 and 02 with 03 for overlap (minwoo0611/HeLiPR-Place-Recognition
  # README). The scans come from simulation.lidar (50 m range, 0.8 m above the road): the HeLiPR LiDARs reach
  # 100 m (VLP-16) to 200 m and more (OS2-128, Avia, Aeries II; datasheets), so nothing is seen here beyond 50 m.
  # The deck-only bridge before issue 33: config/world_bridge_deck_only.yaml.
  world:
    # Seed of the static structure's random choices (missing lamps, signs, gantries, landmarks, buildings, trees).
    seed: 11
    # Deck length (a remainder over whole spans makes two shorter end spans). 26 spans: the routes' 590-600 m (see
    # routes) plus 10-40 m at each end, so every drive starts and ends within the 50 m range of a bank; a mid-size
    # river crossing.
    length_m: 650.0
    # Span between two piers: 25 m, a typical precast prestressed-concrete girder span (25-35 m).
    span_length_m: 25.0
    # The deck is continuous over this many spans, expansion joints only at every 5th pier (125 m units; continuous
    # girder units of 3-5 spans are typical, a joint being a maintenance item; 5 rather than 4 keeps the joints out
    # of step with the 100 m period of the 4 m guard-rail posts, as nothing ties the two on a real bridge).
    joint_every_spans: 5
    # Expansion gap in the deck and barriers at each expansion joint.
    expansion_gap_m: 0.1
    # Deck slab and girder depth under the road surface (span / depth about 1/12-1/15 for 25 m concrete girders).
    deck_thickness_m: 2.0
    # Height of the deck underside above the ground and the water (pier columns span it; a river bridge's
    # flood and navigation clearance, typically 10-15 m).
    clearance_m: 12.0
    # Lanes of each carriageway (two carriageways, either side of the median): a four-lane urban bridge.
    lanes_per_direction: 2
    # Width of one lane: 3.5 m, the Korean road-structure rules' width for arterial roads (AASHTO: 3.6 m).
    lane_width_m: 3.5
    # Width of the median barrier on the centreline (a concrete barrier's base, 0.6-0.8 m).
    median_width_m: 0.8
    # Height of the median barrier: below the 0.8 m sensor of simulation.lidar, so the far carriageway stays in view
    # as it does from a roof LiDAR (about 1.8 m) over a real 0.8 m barrier.
    median_height_m: 0.6
    # Shoulder between the outer lane and the guard rail (parked vehicles stand there; typical 1-2.5 m).
    shoulder_width_m: 2.0
    # Raised sidewalk between the guard rail and the railing (typical 1.5-2.5 m).
    sidewalk_width_m: 2.0
    # Height of the sidewalk curb (typical 0.15-0.25 m).
    curb_height_m: 0.2
    # Top of the guard-rail beam above the road (a W-beam's 0.7-0.8 m).
    guard_rail_height_m: 0.8
    # Guard-rail post spacing from x = 0 (W-beam posts stand 2-4 m apart; 4 m does not divide the span: the posts
    # repeat every 100 m).
    guard_post_spacing_m: 4.0
    # Railing height above the sidewalk (posts, a top rail and a mid rail; pedestrian railings are about 1.1 m).
    railing_height_m: 1.1
    # Railing post spacing from x = 0 (posts next to a pillar are left out; typical 1.5-2.5 m).
    railing_post_spacing_m: 2.5
    # Parapet pillar at every pier and side: footprint [along x, across y] (assumed: the visible repeated pillar).
    pillar_size_m: [1.0, 0.6]
    # Parapet pillar height above the road (assumed).
    pillar_height_m: 2.2
    # Side of the square columns of a river pier under the deck (typical 1.5-2.5 m).
    pier_column_m: 2.0
    # Median lamp posts per span, evenly spaced (arms over both carriageways): one per 25 m, within the 25-40 m
    # spacing of road lighting.
    lamps_per_span: 1
    # Lamp post height above the road (road lighting mounting heights 8-12 m).
    lamp_height_m: 9.0
    # Length of each lamp arm out from the median (outreach 1.5-3 m).
    lamp_arm_m: 2.5
    # Chance a lamp post is missing (assumed: breaks the span-to-span repetition as real poles do not all align).
    p_lamp_missing: 0.1
    # Signs on poles on the sidewalks at random x; the old 400 m deck's density (8), about one per 50 m.
    n_signs: 13
    # Height range [min, max] of a sign plate's lower edge above the road (over a sidewalk a sign clears 2 m or more).
    sign_height_m: [2.0, 3.0]
    # Width range [min, max] of a sign plate (its height is 0.6 x the width; typical roadside sign sizes).
    sign_width_m: [0.6, 1.6]
    # Overhead sign gantries across the road at random x (unique landmarks); the old deck's one per 200 m.
    n_gantries: 3
    # Gantry beam top above the road; the sign boards hang from 0.7 x this height up to the beam (a board's lower
    # edge at 4.9 m, above the 4.5-5 m vertical clearance of a road).
    gantry_height_m: 7.0
    # Unique boxes against the railing (emergency phones, huts, billboards); the old 400 m deck's density (4).
    n_landmarks: 6
    # Length range [min, max] of a landmark along x (assumed).
    landmark_length_m: [1.0, 4.0]
    # Height range [min, max] of a landmark above the sidewalk (assumed).
    landmark_height_m: [1.5, 4.0]
    # Embankment road beyond each deck end at deck level (no railing): 100 m, twice the LiDAR range, covers all a
    # drive that ends 10 m before the deck end can see (real approach ramps run longer: 14 m at 4-5 % is ~300 m).
    approach_m: 100.0
    # Land under the deck within this of each end (flood plain, riverside park and road; tens of metres on a city
    # river): the ground stops there, the river between returns nothing (a LiDAR gets almost no return from
    # water). 60 m puts two piers on each bank at 25 m spans. 2 x this >= length_m: land everywhere.
    bank_length_m: 60.0
    # A pier on a bank is one wall pier of this thickness (typical 1.2-2 m) from the ground to the deck instead of
    # the twin columns and cap beam of a river pier; 0 = river piers everywhere.
    bank_pier_wall_m: 1.5
    # Over the bank spans a protective screen of this height stands on the railing (screens against falling
    # objects where a bridge passes over roads, and noise screens near housing: typically about 2 m); 0 = none.
    screen_height_m: 2.0
    # Building blocks beyond each deck end, on the ground beside the approach road and on the bank beside the
    # bridge (riverside housing and offices); 0 = none.
    n_buildings: 10
    # Height range above the ground: 7- to 20-storey blocks at 3 m per storey (the deck is 14 m above the ground).
    building_height_m: [20.0, 60.0]
    # Length range along x: slab apartment blocks 40-60 m, lower commercial blocks from 15 m.
    building_length_m: [15.0, 60.0]
    # Depth range across y: 12-20 m, a slab block's (one or two flats deep).
    building_depth_m: [12.0, 20.0]
    # Least clearance from the deck edge to a block (riverside road and verge).
    building_setback_m: 20.0
    # Blocks stand within this beyond the setback across and beyond the deck end along x (the first rows; the
    # LiDAR's 50 m reaches no farther).
    building_zone_m: 80.0
    # Street trees on both approach sidewalks, one every this (typical planting interval 8-10 m); 0 = none.
    tree_spacing_m: 8.0
    # Tree height range (street trees such as ginkgo and zelkova: 6-12 m).
    tree_height_m: [6.0, 12.0]
    # Crown width range of those trees.
    tree_crown_m: [3.0, 7.0]
  # How the sequences drive and the traffic they meet (shared by every route).
  drive:
    # Spacing of the dense reference trajectory (frame_id indexes it; a simulation resolution, no physical value).
    sample_spacing_m: 0.05
    # Smooth lateral wander around the lane offset (1 sigma; a driver's lane keeping, standard deviation of lateral
    # position typically 0.15-0.25 m).
    lateral_wander_sigma_m: 0.15
    # Correlation length (Gaussian kernel sigma) of the wander, metres of path (assumed: a slow drift in the lane).
    lateral_wander_correlation_m: 20.0
    # Correlation length (Gaussian kernel sigma) of the speed profile, metres of path (assumed).
    speed_correlation_m: 40.0
    # Nominal car size [length, width, height] (a mid-size car).
    car_size_m: [4.5, 1.8, 1.5]
    # Nominal truck size [length, width, height] (a rigid truck or bus, within the 2.5 m width and 4 m height limits).
    truck_size_m: [11.0, 2.5, 3.6]
    # Share of trucks among the vehicles (heavy vehicles on urban arterials: about 5-20 %; the upper end).
    truck_fraction: 0.2
    # Each vehicle side is its nominal size times 1 + U(-this, this) (assumed: models differ).
    vehicle_size_jitter: 0.15
    # Least gap between two vehicles in the same lane (a queue's standstill gap, 2-3 m).
    vehicle_gap_m: 3.0
  # One sequence per entry, all on the +x carriageway (y < 0) driving +x: seed (traffic, wander, speed, odometry,
  # scan noise), lane_offset_m (lane centres -2.15 and -5.65), start_m (x of the first keyframe), length_m (path),
  # speed_mps and speed_variation (speed within speed_mps * (1 +- this)), vehicles (moving traffic in the other
  # lanes, a static snapshot) and parked_vehicles (on the shoulders). Keyframes every anchors.trajectory_spacing_m.
  # length_m: a query anchor every 10 m gives floor(length / 10) + 1 query groups per evaluation and family, so
  # 600, 600, 600 and 590 m give 61 + 61 + 61 + 60 = 243 per family, 1,701 over 7 families: the query groups of
  # the paper's Table VI Top1 row (tests/test_sim_bridge.py counts them on the anchors).
  # vehicles: over the three other lanes of the 650 m deck (1.95 lane-km), 20, 40, 10 and 30 are about 10, 21, 5
  # and 15 vehicles per km and lane, the HCM density levels of service B, D, A and C (thresholds 7, 11, 16, 22,
  # 28 pc/km/ln): traffic from light to busy, as on recordings made days apart. speed_mps 9-14 (32-50 km/h): urban
  # traffic below a 60 km/h limit. Parked vehicles: a few broken-down or works vehicles (stopping is forbidden).
  routes:
    bridge01: {seed: 301, lane_offset_m: -2.15, start_m: 10.0, length_m: 600.0, speed_mps: 12.0, speed_variation: 0.2,
               vehicles: 20, parked_vehicles: 1}
    bridge02: {seed: 302, lane_offset_m: -2.6, start_m: 25.0, length_m: 600.0, speed_mps: 9.0, speed_variation: 0.3,
               vehicles: 40, parked_vehicles: 2}
    bridge03: {seed: 303, lane_offset_m: -5.65, start_m: 15.0, length_m: 600.0, speed_mps: 14.0, speed_variation: 0.15,
               vehicles: 10, parked_vehicles: 0}
    bridge04: {seed: 304, lane_offset_m: -5.2, start_m: 40.0, length_m: 590.0, speed_mps: 11.0, speed_variation: 0.25,
               vehicles: 30, parked_vehicles: 3}
  # The four evaluations [query, database]: each sequence is the query once and the database once (cyclic), two
  # within a lane (01 vs 02, 03 vs 04: 0.45 m apart) and two across lanes (02 vs 03, 04 vs 01: about 3 m apart).
  pairs: [[bridge01, bridge02], [bridge02, bridge03], [bridge03, bridge04], [bridge04, bridge01]]
  # The HeLiPR protocol (paper Sec. IV-B), on the reference trajectories.
  anchors:
    # Dense trajectory spacing = keyframe spacing of the transfer sequences, metres of path.
    trajectory_spacing_m: 1.0
    # Query anchors every this many metres of path along the query sequence, from its first keyframe.
    query_spacing_m: 10.0
    # Database anchors every this many metres of path along the database sequence, from its first keyframe.
    database_spacing_m: 5.0
    # An anchor pair is positive when the anchors' planar reference distance is below this, metres.
    positive_max_m: 7.5
    # An anchor pair is a hard negative (for HN-acc) when that distance exceeds this, metres.
    hard_negative_min_m: 20.0
  # The evaluation (qcsa.transfer.evaluation). No threshold here: LLR maps and a_delta are the library's fit on all
  # evaluation sequences, delta/horizon/directions/representatives qcsa's, the SPRT llr_tests', the gate gate's.
  evaluation:
    # How QCSA's segments step from a query anchor and its retrieved database anchor (the paper leaves it open):
    # keyframes (one dense 1.0 m keyframe per pair on both sides, as the library's keyframe segments) or anchors
    # (one query anchor per pair, the database side the same distance).
    segment_steps: keyframes

# MapClosures (PRBonn's map-closures 2.2.0, Gupta et al. ICRA 2024; issue 34) as a loop-closure front end, run in its
# own venv (<venv>-map-closures, tools/setup.sh) with a fixed std::random_device (its RANSAC is then the same on every
# run): local maps integrated along the odometry, its density-map closures between them, each turned into a loop
# factor between the maps' middle keyframes (qcsa.admission.map_closures), the policies map_closures and
# map_closures_gicp (paper_tables/map_closures.tex, the robust back ends, the claims).
# Rule for the values, fixed before the sweep: on the training routes (training_sequences, never the evaluation
# sequences), the setting with the most correct minus harmful closures summed over train01-03 (correct: the
# measurement within diagnostics.harmful_error_m / _deg of the reference relative pose of the two anchors; harmful:
# beyond), ties to the most correct closures, then to the package's defaults (threshold nearest 5, resolution
# nearest 0.5 m), then to the length nearest 15 m. tools/map_closures_parameters.py (lengths 5, 10, 15, 20, 30 m x
# resolutions 0.1, 0.15, 0.2, 0.3, 0.5 m x thresholds 3, 5, 8, 10, 15, 20; 11 min) chose 30 m / 0.2 m / 5: one
# closure over the three routes, correct (net +1). Every other setting has net <= 0: at 0.5 m no candidate at all
# (a local map spans the 47 x 29 m room, a 94 x 58 px density image, and ORB skips a 31 px border); finer and
# shorter maps find more, mostly harmful (look-alike aisles, often turned by 180 deg), and the inliers do not tell
# them apart (harmful candidates up to 21 inliers, 32 of them with >= 10; the correct ones 3-15). With 30 m maps a
# route closes only past 150 m (MapClosures compares a map with those at least 4 earlier): on lib01-04 (70 m) none.
map_closures:
  # A new local map every this much odometry travel, metres. The package has no such length: its pipeline
  # (map_closures.pipeline) starts a new map when the scan is more than KISS-ICP's max_range, 100 m, from the
  # current map's first scan, which would leave our 70 m routes one map each.
  local_map_length_m: 30.0
  # Density-map cell (bird's-eye point counts) and voxel size of the local maps, metres (package default 0.5).
  density_map_resolution_m: 0.2
  # A closure counts when it has more RANSAC inliers than this (package default 5, kept when > 5).
  inlier_threshold: 5
