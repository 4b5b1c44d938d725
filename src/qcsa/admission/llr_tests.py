"""The LLR ablation stages of Table V (paper Sec. V-C), pair-level admission before any geometry.

Every retrieved candidate pair (q, t_m) is tested on its own (several per
query may be admitted):

* Stages 1 and 2, the fixed-boundary LLR test: a Wald SPRT along each of the
  pair's direction paths {(q + i, t_m + s i)}: the cumulative clipped LLR
  accepts at the first i where it reaches ``accept_llr`` and rejects where it
  falls to ``reject_llr``; a path that ends (at n_max pairs, or where it leaves
  the valid past) undecided rejects (truncated SPRT). The pair is admitted when
  some direction accepts. Stage 1 uses the generic non-loop null, Stage 2 the
  hard-negative null.
* Stage 3, the pair-level quantile: the pair's statistic is its best segment
  score T over directions and horizons (the evidence QCSA uses), admitted at
  or above the fold's finite-sample gamma quantile of the calibration
  hard-negative pair statistics.

Stage 4 is QCSA itself (query-level boundary, representatives, the gate).
"""

from __future__ import annotations

import numpy as np

from qcsa.segments import SegmentPaths


def sprt_admissions(paths: SegmentPaths, pair_llr: np.ndarray, *, accept_llr: float, reject_llr: float) -> np.ndarray:
    """(N, M) bool: candidate pairs some direction of which the truncated SPRT accepts."""
    if not reject_llr < 0 < accept_llr:
        raise ValueError(f"need reject_llr < 0 < accept_llr, got {reject_llr} / {accept_llr}")
    cumulative = np.cumsum(np.where(paths.exists, pair_llr, 0.0), axis=-1)
    n_max = cumulative.shape[-1]
    first_accept = np.where((cumulative >= accept_llr) & paths.exists, np.arange(n_max), n_max).min(axis=-1)
    first_reject = np.where((cumulative <= reject_llr) & paths.exists, np.arange(n_max), n_max).min(axis=-1)
    accepted = first_accept < first_reject  # (N, M, S)
    return accepted.any(axis=-1)


def quantile_admissions(pair_statistic: np.ndarray, boundary: float) -> np.ndarray:
    """(N, M) bool: candidate pairs whose statistic reaches the pair-level boundary."""
    return np.isfinite(pair_statistic) & (pair_statistic >= boundary)
