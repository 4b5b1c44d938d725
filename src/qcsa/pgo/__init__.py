"""From loop factors to trajectories: the SE(2) pose graph and what is measured on it.

:mod:`qcsa.pgo.graph` builds and solves the graph (GTSAM, capped Levenberg-Marquardt);
:mod:`qcsa.pgo.evaluation` optimises a policy's factors per sequence and writes its metrics record;
:mod:`qcsa.pgo.trajectories` is the trajectory file format (``pgo/<policy>/<descriptor>.parquet``, no GTSAM);
:mod:`qcsa.pgo.robust_backends` runs the same factors under robust back ends, :mod:`qcsa.pgo.pcm` is the
pairwise-consistency check of the ``pcm`` back end.

Nothing is imported here: importers name the submodule, so a job's code hash holds only the modules it uses.
"""
