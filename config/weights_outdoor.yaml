# The outdoor training protocol of the shipped checkpoints (weights/README.md): the paper's checkpoints were
# trained outdoors and used in the library without fine-tuning. Here every learned family trains on outdoor
# bridge worlds (qcsa.sim.bridge, the world family of Table VI, with other seeds and layouts than its
# evaluation bridge) and is selected on held-out bridge drives; no library scan is used for training or for
# choosing a step. The default (config/config.yaml) is the optimistic protocol: library worlds.
#
#   snakemake -j2 --configfile config/weights_outdoor.yaml -- weights/outdoor/minkloc3d_v2.pt
#
# Only the worlds (and the schedule, below) change: each family keeps its loss, learning rate and place
# thresholds (descriptors.<family>.params.training), so a difference to the library checkpoint is the world's.
# To evaluate a checkpoint in the library, point descriptors.<family>.params.weights at weights/outdoor/<family>.pt.
weights_training:
  weights_dir: weights/outdoor
  # null removes the default's library worlds and routes.
  worlds:
    wa: null
    wb: null
    wc: null
    # Bridges (transfer.world keys replaced): span length, deck length (a whole number of spans), lanes,
    # lamps and unique objects differ from world to world and from the Table VI bridge (seed 11, 25 m spans).
    oa: {kind: bridge, seed: 1011, world: {}}
    ob: {kind: bridge, seed: 2011, world: {span_length_m: 30.0, length_m: 450.0, lamps_per_span: 2, n_signs: 10}}
    oc: {kind: bridge, seed: 3011, world: {span_length_m: 20.0, lanes_per_direction: 3, n_gantries: 3}}
    ov: {kind: bridge, seed: 4011, world: {span_length_m: 35.0, length_m: 420.0, n_landmarks: 6}}
  # Drives (the keys of a transfer.routes entry): lane centres -2.15, -5.65 (and -9.15 with three lanes). Each
  # training bridge has two drives less than 1 m apart (-2.15 / -2.6 or -5.2 / -5.65): positives at 1 m.
  sequences:
    wt01: null
    wt02: null
    wt03: null
    wt04: null
    wt05: null
    wt06: null
    wv01: null
    wv02: null
    bt01: {world: oa, seed: 501, lane_offset_m: -2.15, start_m: 10.0, length_m: 370.0, speed_mps: 12.0,
           speed_variation: 0.2, vehicles: 12, parked_vehicles: 1}
    bt02: {world: oa, seed: 502, lane_offset_m: -5.65, start_m: 20.0, length_m: 360.0, speed_mps: 10.0,
           speed_variation: 0.25, vehicles: 20, parked_vehicles: 2}
    bt03: {world: oa, seed: 503, lane_offset_m: -2.6, start_m: 5.0, length_m: 380.0, speed_mps: 14.0,
           speed_variation: 0.15, vehicles: 8, parked_vehicles: 0}
    bt04: {world: ob, seed: 504, lane_offset_m: -2.15, start_m: 15.0, length_m: 420.0, speed_mps: 11.0,
           speed_variation: 0.2, vehicles: 15, parked_vehicles: 2}
    bt05: {world: ob, seed: 505, lane_offset_m: -5.2, start_m: 30.0, length_m: 400.0, speed_mps: 13.0,
           speed_variation: 0.3, vehicles: 25, parked_vehicles: 1}
    bt06: {world: ob, seed: 506, lane_offset_m: -5.65, start_m: 10.0, length_m: 430.0, speed_mps: 9.0,
           speed_variation: 0.2, vehicles: 6, parked_vehicles: 3}
    bt07: {world: oc, seed: 507, lane_offset_m: -2.15, start_m: 10.0, length_m: 370.0, speed_mps: 12.0,
           speed_variation: 0.25, vehicles: 18, parked_vehicles: 1}
    bt08: {world: oc, seed: 508, lane_offset_m: -2.6, start_m: 20.0, length_m: 360.0, speed_mps: 10.0,
           speed_variation: 0.2, vehicles: 10, parked_vehicles: 2}
    bt09: {world: oc, seed: 509, lane_offset_m: -5.65, start_m: 5.0, length_m: 380.0, speed_mps: 14.0,
           speed_variation: 0.15, vehicles: 22, parked_vehicles: 0}
    # Held out: two drives of one bridge in nearly the same lane (0.45 m apart, as bridge01 / bridge02). The
    # second queries the first (cross-sequence top-1, positives within transfer.anchors.positive_max_m, 7.5 m:
    # Table VI's protocol; at the library's 1 m every family scores about 0.00-0.05 here, too little to select on).
    bv01: {world: ov, seed: 510, lane_offset_m: -2.15, start_m: 10.0, length_m: 390.0, speed_mps: 12.0,
           speed_variation: 0.2, vehicles: 14, parked_vehicles: 1}
    bv02: {world: ov, seed: 511, lane_offset_m: -2.6, start_m: 20.0, length_m: 380.0, speed_mps: 10.0,
           speed_variation: 0.25, vehicles: 20, parked_vehicles: 2}
  validation: [bv01, bv02]
  # Positives are revisits (= retrieval.exclusion_frames): on a one-way drive only other drives' keyframes. With
  # 0, 82 % of the positive pairs within 1 m (71 % within 3 m) were a drive's own neighbouring keyframes, which
  # share its traffic snapshot: MinkLoc3Dv2's training loss fell (0.36 -> 0.18 in 400 steps) while held-out
  # recall@1 stayed at its untrained 0.03-0.04.
  positive_min_gap_frames: 25
  # Schedule of this protocol's runs (one session's budget): validation every 100 steps, stop after 4 without a
  # new best; OverlapTransformer (6-7 s per step on one core) at most 600 steps (its library run's best was step
  # 200), MinkLoc3Dv2 the library run's 3000, LoGG3D-Net the default's.
  eval_every: 100
  patience: 4
  training:
    overlap_transformer: {steps: 600}
