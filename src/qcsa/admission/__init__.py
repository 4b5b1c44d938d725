"""Loop admission: the pairs a policy proposes, their gate results and the factors it inserts.

Every policy follows the same three steps (docs/architecture.md):

1. **Proposals** (:mod:`qcsa.admission.proposals`): the keyframe pairs (q, t)
   of one descriptor family the policy wants verified, with the descriptor's
   yaw estimate as the registration's initial guess
   (``proposals/{policy}/{descriptor}.parquet``, all sequences).
2. **Gate** (:mod:`qcsa.gate.cache`): one job per (descriptor,
   sequence) registers the union of every policy's proposals once, through a
   cache that survives re-runs (``gate/{descriptor}/{seq}.parquet``).
3. **Factors** (:mod:`qcsa.admission.factors`): the policy reads the gate
   results and inserts loop factors with the G-ICP relative pose as the
   measurement (``factors/{policy}/{descriptor}.parquet``), plus per-sequence
   counters (query groups, gate evaluations). The per-sequence step is
   :func:`qcsa.admission.factors.sequence_factors`; a policy only supplies its
   candidates and its decision among the gated ones.

A policy never registers a pair itself. :mod:`qcsa.admission.top1` is the
Top1+G-ICP baseline, :mod:`qcsa.admission.qcsa` QCSA, :mod:`qcsa.admission.same_budget`
the sparse rows of Table IV; :mod:`qcsa.pgo.evaluation` turns factors into a
pose graph, a trajectory and the paper's metrics (:class:`qcsa.metrics.record.MetricsRecord`).
"""
