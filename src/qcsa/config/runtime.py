"""``runtime``: the runtime table of paper Sec. V-F (:mod:`qcsa.diagnostics.runtime`)."""

from __future__ import annotations

from qcsa.config.base import Name, PositiveInt, Section


class RuntimeConfig(Section):
    """The runtime table (paper Sec. V-F): the timed sequence and the repeats of the admission timing."""

    sequence: Name | None  # None: the evaluation sequence with the highest wrong-far top-1 rate
    repeats: PositiveInt
    # Pairs timed per family: a uniform sample of the pairs requested on the timed sequence (None: every pair).
    gate_sample_pairs: PositiveInt | None
