# The training run of the shipped LoGG3D-Net checkpoint, weights/logg3d_net.pt (weights/README.md, "the shipped
# run"): the default library worlds and schedule, with revisit-only positives and OverlapTransformer's places,
# capped at 3000 steps (it early-stopped at 2800 and kept step 1800):
#
#   snakemake -j2 --configfile config/weights_logg3d.yaml -- weights/logg3d_net.pt
#
weights_training:
  # Positives are revisits: two keyframes of one route count as positives only 25 or more keyframes apart
  # (= retrieval.exclusion_frames). The shipped MinkLoc3Dv2 and OverlapTransformer runs used 0.
  positive_min_gap_frames: 25
  training:
    # OverlapTransformer's places (3 m / 10 m) instead of the in-pipeline 1 m / 5 m; the release's rate 1e-3.
    logg3d_net: {steps: 3000, positive_m: 3.0, negative_m: 10.0}
