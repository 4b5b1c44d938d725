"""Calibration validity: does a_delta let a fraction delta of held-out hard-negative queries trigger?

The boundary a_delta = Z_(r), r = ceil((n_cal + 1)(1 - delta)), of a LOSO fold is set on the sorted
hard-negative query maxima of the calibration sequences (:mod:`qcsa.calibration`). Here it is applied to the
fold's held-out test sequence, whose candidate paths are classified exactly as the calibration classifies its
own (:func:`qcsa.calibration.path_classes` with the fold's horizon). Each test query with at least one
candidate path has a *kind*:

* ``positive``: some path overlaps a reference segment (OverlapClass.OVERLAP): a true revisit;
* ``ambiguous``: no overlapping path, some ambiguous one (1 .. min_pairs - 1 matched cluster pairs);
* ``hard_negative``: every path is a clear hard negative (no matched cluster pair);
* ``no_path`` (queries without any candidate path; they never trigger).

Per fold and delta the measures are the share of ``hard_negative`` queries whose Z_q (the best T over all
their paths, the admission statistic) reaches a_delta (the query-level trigger rate of clear hard
negatives, the promise of Sec. III-D), the same share for ``positive`` queries (how often true revisits reach
geometry), and the calibration statistic itself on the test sequence: for every test query with a clear
hard-negative path, whether its largest T over those paths reaches a_delta (``hn_maxima_*``; this is the
quantity the calibration ranks, so it is the one exchangeability speaks about).

**Band.** If the test statistics and the n calibration maxima are exchangeable and continuous, the
probability that a test statistic reaches Z_(r), given the calibration set, is Beta(n + 1 - r, r)
distributed, so the number of triggers among m test queries is Beta-Binomial(m, n + 1 - r, r). The band is
the central ``BAND_LEVEL`` interval of that count (the smallest k with CDF >= (1 - level) / 2 and the
smallest with CDF >= (1 + level) / 2) divided by m. A fold whose a_delta is +inf (r > n or no LLR evidence)
triggers nothing: its count is 0 with certainty. Pooled rows (over the folds of a family, or over every
fold of every family) use the distribution of the sum of the folds' counts, the convolution of their
Beta-Binomial distributions, i.e. the folds are treated as independent although they share calibration
sequences. The band assumes what the data need not give: consecutive keyframes of a sequence are far from
independent and the held-out route need not look like the others, so an empirical rate outside the band
says the sequences are not exchangeable, not that the rank rule is wrong; ties (clipped LLRs) make ">="
trigger more often than the continuous band.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from qcsa.calibration import FoldCalibration, conformal_rank, path_classes
from qcsa.labels import OverlapClass, ReferenceLabels
from qcsa.scores.storage import ScoreFile
from qcsa.segments import SegmentPaths, pair_values, path_scores, segment_paths

QUERY_KINDS = ("positive", "hard_negative", "ambiguous", "no_path")
BAND_LEVEL = 0.95
POOLED = "pooled"
VALIDITY_COLUMNS = (
    "descriptor", "fold", "delta", "n_cal", "boundary", "n_hn_queries", "triggered", "empirical", "band_low",
    "band_high", "n_positive_queries", "positive_triggered", "positive_trigger_rate", "n_ambiguous_queries",
    "n_hn_maxima", "hn_maxima_triggered", "hn_maxima_empirical", "hn_maxima_band_low", "hn_maxima_band_high",
)  # fmt: skip


def query_kinds(classes: np.ndarray) -> np.ndarray:
    """(N,) str kind of QUERY_KINDS of every query from its (N, ...) path classes (-1 where no path)."""
    flat = np.asarray(classes).reshape(len(classes), -1)
    kinds = np.full(len(flat), "no_path", dtype=object)
    kinds[(flat == OverlapClass.HARD_NEGATIVE).any(axis=1)] = "hard_negative"
    kinds[(flat == OverlapClass.AMBIGUOUS).any(axis=1)] = "ambiguous"
    kinds[(flat == OverlapClass.OVERLAP).any(axis=1)] = "positive"
    return kinds


def candidate_path_classes(
    score_file: ScoreFile,
    labels: ReferenceLabels,
    *,
    directions: list[int],
    horizon: tuple[int, int],
    min_pairs: int,
    max_gap: int,
) -> tuple[SegmentPaths, np.ndarray]:
    """(paths, classes) of one within-sequence score file, built and classified as the calibration does."""
    paths = segment_paths(score_file.topm_idx, directions, horizon, score_file.exclusion)
    return paths, path_classes(paths, labels, min_pairs=min_pairs, max_gap=max_gap)


def held_out_statistics(scores: np.ndarray, classes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(Z_q, hard-negative maximum) per query from (N, M, S, n_max) path scores T and classes.

    Z_q is the best T over every path (-inf without a path), the value
    :func:`qcsa.segments.best_segments` gives the admission; the hard-negative maximum the best T over the
    query's clear hard-negative paths (-inf without one), the statistic the calibration sorts.
    """
    flat_scores = scores.reshape(len(scores), -1)
    z = flat_scores.max(axis=1, initial=-np.inf)
    hard_negative = classes.reshape(len(classes), -1) == OverlapClass.HARD_NEGATIVE
    return z, np.where(hard_negative, flat_scores, -np.inf).max(axis=1, initial=-np.inf)


def fold_scores(score_file: ScoreFile, fold: FoldCalibration, paths: SegmentPaths) -> np.ndarray:
    """(N, M, S, n_max) T of every candidate path of the held-out sequence under the fold's LLR map."""
    return path_scores(paths, fold.hard_negative_llr(pair_values(paths, score_file.values)))


def fold_rows(
    descriptor: str, fold: FoldCalibration, scores: np.ndarray, classes: np.ndarray, deltas: list[float]
) -> list[dict]:
    """Trigger counts of one fold's held-out queries at every delta (no band yet; see :func:`validity_table`)."""
    z, hn_max = held_out_statistics(scores, classes)
    kinds = query_kinds(classes)
    rows = []
    for delta in deltas:
        boundary = fold.query_boundary(delta)
        triggers = z >= boundary
        rows.append(
            {
                "descriptor": descriptor,
                "fold": fold.test_seq,
                "delta": float(delta),
                "n_cal": len(fold.query_maxima),
                "boundary": boundary,
                "n_hn_queries": int((kinds == "hard_negative").sum()),
                "triggered": int((triggers & (kinds == "hard_negative")).sum()),
                "n_positive_queries": int((kinds == "positive").sum()),
                "positive_triggered": int((triggers & (kinds == "positive")).sum()),
                "n_ambiguous_queries": int((kinds == "ambiguous").sum()),
                "n_hn_maxima": int(np.isfinite(hn_max).sum()),
                "hn_maxima_triggered": int((hn_max >= boundary).sum()),
            }
        )
    return rows


def held_out_rows(
    score_file: ScoreFile,
    labels: ReferenceLabels,
    fold: FoldCalibration,
    deltas: list[float],
    *,
    directions: list[int],
    min_pairs: int,
    max_gap: int,
) -> list[dict]:
    """:func:`fold_rows` of one descriptor's fold on its held-out sequence, paths at the fold's horizon."""
    if score_file.query_seq != fold.test_seq:
        raise ValueError(f"fold of {fold.test_seq} applied to the scores of {score_file.query_seq}")
    paths, classes = candidate_path_classes(
        score_file, labels, directions=directions, horizon=fold.horizon, min_pairs=min_pairs, max_gap=max_gap
    )
    return fold_rows(score_file.descriptor, fold, fold_scores(score_file, fold, paths), classes, deltas)


def trigger_count_pmf(n_cal: int, delta: float, m: int, finite: bool) -> np.ndarray:
    """(m + 1,) probabilities of k = 0 .. m triggers among m exchangeable test queries (module docstring)."""
    if not finite:
        pmf = np.zeros(m + 1)
        pmf[0] = 1.0
        return pmf
    r = conformal_rank(n_cal, 1.0 - delta)
    return beta_binomial_pmf(m, n_cal + 1 - r, r)


def beta_binomial_pmf(m: int, a: float, b: float) -> np.ndarray:
    """(m + 1,) Beta-Binomial(m, a, b) probabilities of k = 0 .. m (a, b > 0), in log space as
    ``scipy.stats.betabinom.pmf`` computes them: C(m, k) B(k + a, m - k + b) / B(a, b)."""
    # scipy.special, not scipy.stats (0.6 s to import): the funnel job imports this module and never needs it.
    from scipy.special import betaln

    k = np.arange(m + 1, dtype=np.float64)
    log_pmf = -np.log(m + 1) - betaln(m - k + 1, k + 1) + betaln(k + a, m - k + b) - betaln(a, b)
    return np.clip(np.exp(log_pmf), 0.0, 1.0)


def central_interval(pmf: np.ndarray, level: float = BAND_LEVEL) -> tuple[int, int]:
    """(low, high) counts: the smallest k with CDF >= (1 - level) / 2 and the smallest with CDF >= (1 + level) / 2."""
    cdf = np.cumsum(pmf)
    cdf /= cdf[-1]
    tail = (1.0 - level) / 2.0
    # A relative tolerance keeps a CDF that equals a quantile level up to rounding on the lower count.
    low = int(np.searchsorted(cdf, tail * (1 - 1e-12), side="left"))
    high = int(np.searchsorted(cdf, (1.0 - tail) * (1 - 1e-12), side="left"))
    return low, min(high, len(pmf) - 1)


def _band(parts: list[tuple[int, float, int, bool]]) -> tuple[float, float]:
    """Band (shares) of the summed trigger count of independent folds given as (n_cal, delta, m, finite)."""
    total = sum(m for _, _, m, _ in parts)
    if total == 0:
        return math.nan, math.nan
    pmf = np.ones(1)
    for n_cal, delta, m, finite in parts:
        pmf = np.convolve(pmf, trigger_count_pmf(n_cal, delta, m, finite))
    low, high = central_interval(pmf)
    return low / total, high / total


def _share(count: int, total: int) -> float:
    return count / total if total else math.nan


def validity_table(fold_table: pd.DataFrame) -> pd.DataFrame:
    """Per-fold rows of :func:`fold_rows` with shares and bands, then pooled rows per family and overall.

    Pooled rows sum the counts and n_cal of their folds, leave ``boundary`` NaN and take the band of the
    convolved per-fold distributions. Row order: per family and delta its folds then its pooled row; the
    overall pooled rows (one per delta) last.
    """
    records = fold_table.assign(finite=np.isfinite(fold_table["boundary"].to_numpy(dtype=np.float64)))
    records = records.to_dict("records")
    deltas = sorted({row["delta"] for row in records})
    out = []
    for descriptor in dict.fromkeys(row["descriptor"] for row in records):
        for delta in deltas:
            folds = [row for row in records if row["descriptor"] == descriptor and row["delta"] == delta]
            out += [_validity_row(descriptor, row["fold"], [row]) for row in folds]
            out.append(_validity_row(descriptor, POOLED, folds))
    for delta in deltas:
        out.append(_validity_row(POOLED, POOLED, [row for row in records if row["delta"] == delta]))
    return pd.DataFrame(out, columns=list(VALIDITY_COLUMNS))


def _validity_row(descriptor: str, fold: str, part: list[dict]) -> dict:
    """One output row from the fold rows it sums (one row: that fold; more: a pooled row)."""

    def total(key: str) -> int:
        return int(sum(row[key] for row in part))

    row = {
        "descriptor": descriptor,
        "fold": fold,
        "delta": part[0]["delta"],
        "n_cal": total("n_cal"),
        "boundary": part[0]["boundary"] if fold != POOLED else math.nan,
    }
    measures = (("", "n_hn_queries", "triggered"), ("hn_maxima_", "n_hn_maxima", "hn_maxima_triggered"))
    for prefix, n_key, k_key in measures:
        low, high = _band([(r["n_cal"], r["delta"], r[n_key], r["finite"]) for r in part])
        row |= {n_key: total(n_key), k_key: total(k_key), f"{prefix}band_low": low, f"{prefix}band_high": high}
        row[f"{prefix}empirical"] = _share(total(k_key), total(n_key))
    row |= {
        "n_positive_queries": total("n_positive_queries"),
        "positive_triggered": total("positive_triggered"),
        "positive_trigger_rate": _share(total("positive_triggered"), total("n_positive_queries")),
        "n_ambiguous_queries": total("n_ambiguous_queries"),
    }
    return row
