"""Reference trajectories with reference loop segments, and a top view of the world."""

from qcsa.config import WorldConfig
from qcsa.io.sequence import planar_poses, read_keyframes
from qcsa.labels import ReferenceLabels
from qcsa.report.figures import plot_reference_trajectories, plot_world_top_view
from qcsa.sim.world import build_library_world

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
inputs, params = snakemake.input, snakemake.params
trajectories = [planar_poses(read_keyframes(path), "ref")[:, :2] for path in inputs.keyframes]
labels = [ReferenceLabels.load(path) for path in inputs.labels]
plot_reference_trajectories(list(zip(params.sequences, trajectories, labels)), snakemake.output.trajectories)

world = build_library_world(WorldConfig.model_validate(params.world))
footprints, categories = world.footprints()
structure = categories != "book"  # books sit inside the shelves; drawing them adds nothing from above
plot_world_top_view(
    footprints[structure],
    categories[structure],
    (0.0, 0.0, float(world.extent[0]), float(world.extent[1])),
    list(zip(params.sequences, trajectories)),
    snakemake.output.world,
)
log.info("figures written")
