"""The fixed-transfer validation (paper Sec. IV-B, HeLiPR paragraph; Table VI).

:mod:`qcsa.transfer.anchors` takes the anchors and labels their pairs, :mod:`qcsa.transfer.gate` registers
cross-sequence pairs with the shared gate, :mod:`qcsa.transfer.evaluation` runs the five policies and writes
their outcomes.

Nothing is imported here: importers name the submodule, so a job's code hash holds only the modules it uses.
"""
