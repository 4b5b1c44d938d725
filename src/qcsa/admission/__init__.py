"""Loop admission: the pairs a policy proposes, their gate results and the factors it inserts.

Every policy follows the same three steps (DESIGN.md §4):

1. **Proposals** (:mod:`qcsa.admission.proposals`): the keyframe pairs (q, t)
   of one descriptor family the policy wants verified, with the descriptor's
   yaw estimate as the registration's initial guess
   (``proposals/{policy}/{descriptor}.parquet``, all sequences).
2. **Gate** (:mod:`qcsa.admission.gating`): one job per (descriptor,
   sequence) registers the union of every policy's proposals once, through a
   cache that survives re-runs (``gate/{descriptor}/{seq}.parquet``).
3. **Factors** (:mod:`qcsa.admission.factors`): the policy reads the gate
   results and inserts loop factors with the G-ICP relative pose as the
   measurement (``factors/{policy}/{descriptor}.parquet``), plus per-sequence
   counters (query groups, gate evaluations).

A policy never registers a pair itself. :mod:`qcsa.admission.top1` is the
Top1+G-ICP baseline; :mod:`qcsa.admission.evaluation` turns factors into a
pose graph, a trajectory and the paper's metrics.
"""
