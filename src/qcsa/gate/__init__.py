"""The shared G-ICP gate: one registration per proposed pair, cached, and the precision decision.

* ``qcsa.gate.table``: the gate table (columns, files, lookup) and :func:`passes_gate`; light to import (the factor and
  table jobs read it).
* ``qcsa.gate.registration``: G-ICP backends (small_gicp, Open3D) and batch registration.
* ``qcsa.gate.cache``: the gate job: requests of all policies, the registration cache, its key.

The planar pose math the gate is judged with (``transform_to_se2``, ``relative_pose_error``,
``reference_relative_poses``) lives in ``qcsa.poses``.
"""
