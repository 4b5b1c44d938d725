"""Evaluation metrics (paper Sec. IV-B, "Metrics") and the record that stores them.

:mod:`qcsa.metrics.counts` counts loop factors (P, R, FA/1k, Acc./q, G-ICP/q, HN-acc, the measurement check),
:mod:`qcsa.metrics.trajectory` measures trajectories (ATE), :mod:`qcsa.metrics.factor_quality` and
:mod:`qcsa.metrics.harm` judge factors by their measurement (harmful, correctly measured; beside the paper's
metrics), and :mod:`qcsa.metrics.record` is the :class:`~qcsa.metrics.record.MetricsRecord` of one (policy,
descriptor) and its JSON file.

Nothing is imported here: importers name the submodule, so a job's code hash holds only the modules it uses.
"""
