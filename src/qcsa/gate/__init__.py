"""The shared G-ICP gate: one registration per proposed pair, cached, and the precision decision.

* ``qcsa.gate.table``: the gate table (columns, files, lookup) and :func:`passes_gate`; light to import,
  re-exported here for the factor and table jobs.
* ``qcsa.gate.registration``: G-ICP backends (small_gicp, Open3D) and batch registration.
* ``qcsa.gate.cache``: the gate job: requests of all policies, the registration cache, its key.

The planar pose math the gate is judged with (``transform_to_se2``, ``relative_pose_error``,
``reference_relative_poses``) lives in ``qcsa.poses``.
"""

from qcsa.gate.table import (
    GATE_COLUMNS,
    SETTING_COLUMNS,
    TRANSFORM_COLUMNS,
    GateTableError,
    gate_transforms,
    lookup,
    passes_gate,
    read_gate_table,
    validate_gate_table,
    write_gate_table,
)

__all__ = [
    "GATE_COLUMNS",
    "SETTING_COLUMNS",
    "TRANSFORM_COLUMNS",
    "GateTableError",
    "gate_transforms",
    "lookup",
    "passes_gate",
    "read_gate_table",
    "validate_gate_table",
    "write_gate_table",
]
