"""Leave-one-sequence-out calibration of QCSA (paper Sec. III-B, III-D and IV-B).

For each test sequence, everything is fitted on the other evaluation
sequences of the same descriptor family:

* the clipped LLR map l(x) = clip(log f+(x) / f0(x)) on a score grid. f+ is
  fitted to the top-M scores whose motion-cluster pair is reference-positive;
  the null f0 is either the hard-negative one (top-M scores of non-adjacent
  reference-negative cluster pairs, QCSA and LLR Stage 2+) or the generic
  non-loop one (every valid reference-negative score of the full matrix, or of
  the stored uniform sample of valid pairs of a "paths" score file, Stage 1).
  Both are 1-D Gaussian KDEs (scipy, Scott's bandwidth);
* the sorted hard-negative query maxima: per calibration query, the largest
  segment score T over its candidate paths that are clear hard negatives
  (overlap class HARD_NEGATIVE, :func:`qcsa.labels.classify_overlap`), so any
  delta gives a_delta = Z_(r), r = ceil((n_cal + 1)(1 - delta)), by indexing;
* the sorted pair-level hard-negative statistics of LLR Stage 3: per
  calibration candidate pair (q, t_m), the best T over its directions and
  horizons, kept when that best path is a clear hard negative.

Degenerate samples: a class with fewer than ``min_samples`` scores makes the
map invalid, and an invalid map gives no evidence at all (every boundary is
+inf: nothing triggers), with a warning. A class whose KDE bandwidth would fall
below ``min_bandwidth_fraction`` of the pooled score span (zero variance
included) is fitted with that bandwidth instead, with a warning. Outside its
grid the map takes the value at the nearest grid end.

The two maps do not depend on the segment horizon (only the query maxima and
pair statistics do): :func:`fit_fold_maps` fits them once per held-out
sequence and :func:`calibrate_fold` turns them into that fold at each horizon.
:func:`calibrate_all` fits the same file on every evaluation sequence
(``calibration/{descriptor}/h{n_min}-{n_max}/all.npz``, ``test_seq`` "all"):
the library calibration the fixed-transfer evaluation carries over.
:func:`calibrate_loso` does all of it for one descriptor (the ``calibration`` job).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np

from qcsa.config import LabelsConfig
from qcsa.io.atomic import atomic_write
from qcsa.io.errors import QcsaFormatError
from qcsa.io.files import read_npz
from qcsa.labels import OverlapClass, ReferenceLabels, classify_overlap, likelihood_sample_masks
from qcsa.scores.storage import ScoreFile
from qcsa.segments import SegmentPaths, pair_values, path_positions, path_scores, segment_paths


class CalibrationFormatError(QcsaFormatError):
    """A calibration file does not follow its format; the message names the file."""


# --------------------------------------------------------------------------- likelihoods and the LLR map


@dataclass(frozen=True, eq=False)
class LlrMap:
    """A clipped LLR l(x) tabulated on an ascending score grid; ``valid`` False means "no evidence".

    ``log_positive`` and ``log_null`` are the log KDE densities on the grid
    (for figures); ``n_positive`` and ``n_null`` the sample sizes.
    """

    grid: np.ndarray
    llr: np.ndarray
    log_positive: np.ndarray
    log_null: np.ndarray
    n_positive: int
    n_null: int
    valid: bool

    def __call__(self, scores: np.ndarray) -> np.ndarray:
        """l(x) of every score (linear interpolation on the grid, edge values outside), NaN stays NaN."""
        scores = np.asarray(scores, dtype=np.float64)
        if not self.valid:
            return np.where(np.isnan(scores), np.nan, 0.0)
        return np.where(np.isnan(scores), np.nan, np.interp(np.nan_to_num(scores), self.grid, self.llr))


#: Grid points per block of :func:`log_gaussian_kde` (bounds the (block, sample) kernel matrix in memory).
KDE_GRID_BLOCK = 16


def log_gaussian_kde(sample: np.ndarray, grid: np.ndarray, bandwidth: float) -> np.ndarray:
    """Log density on ``grid`` of the Gaussian KDE of 1-D ``sample`` with kernel standard deviation ``bandwidth``.

    log f(x) = logsumexp_i(-(x - s_i)^2 / (2 h^2)) - log n - log h - log(2 pi) / 2, in elementwise NumPy arithmetic
    (no BLAS, whose kernels and last bits follow the CPU; scipy's ``gaussian_kde`` goes through them), over blocks
    of grid points.
    """
    sample = np.asarray(sample, dtype=np.float64)
    out = np.empty(len(grid))
    for start in range(0, len(grid), KDE_GRID_BLOCK):
        block = np.asarray(grid[start : start + KDE_GRID_BLOCK], dtype=np.float64)
        exponent = -0.5 * ((block[:, None] - sample[None, :]) / bandwidth) ** 2
        peak = exponent.max(axis=1)
        out[start : start + len(block)] = peak + np.log(np.exp(exponent - peak[:, None]).sum(axis=1))
    return out - np.log(len(sample)) - np.log(bandwidth) - 0.5 * np.log(2.0 * np.pi)


def _log_density(sample: np.ndarray, grid: np.ndarray, min_bandwidth: float, name: str, warnings: list[str]):
    """Log of the Gaussian KDE of ``sample`` on ``grid``: Scott's bandwidth (std with ddof 1 times n^(-1/5), as
    scipy's ``gaussian_kde``), floored at ``min_bandwidth``."""
    std = float(np.std(sample, ddof=1)) if np.ptp(sample) > 0 else 0.0
    scott = len(sample) ** (-1.0 / 5.0)
    if std * scott >= min_bandwidth:
        return log_gaussian_kde(sample, grid, std * scott)
    warnings.append(
        f"{name}: KDE bandwidth {std * scott:.3g} below the floor {min_bandwidth:.3g} "
        f"(std {std:.3g} over {len(sample)} scores); fitted with the floor"
    )
    return log_gaussian_kde(sample, grid, min_bandwidth)


def fit_llr_map(
    positive: np.ndarray,
    null: np.ndarray,
    *,
    clip: tuple[float, float],
    grid_points: int,
    min_samples: int,
    min_bandwidth_fraction: float,
) -> tuple[LlrMap, list[str]]:
    """The clipped LLR map of f+ (from ``positive`` scores) against f0 (from ``null`` scores), and warnings."""
    positive = np.asarray(positive, dtype=np.float64)
    null = np.asarray(null, dtype=np.float64)
    positive, null = positive[np.isfinite(positive)], null[np.isfinite(null)]
    warnings: list[str] = []
    for name, sample in (("f+", positive), ("f0", null)):
        if len(sample) < max(min_samples, 2):
            warnings.append(f"{name}: {len(sample)} scores, fewer than {max(min_samples, 2)}: no LLR evidence")
    pooled = np.concatenate([positive, null])
    span = float(np.ptp(pooled)) if len(pooled) else 0.0
    if not warnings and span == 0.0:
        warnings.append("f+ and f0: every score is the same value: no LLR evidence")
    if warnings:
        empty = np.zeros(2)
        return LlrMap(empty, empty, empty, empty, len(positive), len(null), valid=False), warnings
    grid = np.linspace(pooled.min() - 0.05 * span, pooled.max() + 0.05 * span, grid_points)
    floor = min_bandwidth_fraction * span
    log_positive = _log_density(positive, grid, floor, "f+", warnings)
    log_null = _log_density(null, grid, floor, "f0", warnings)
    llr = np.clip(log_positive - log_null, clip[0], clip[1])
    return LlrMap(grid, llr, log_positive, log_null, len(positive), len(null), valid=True), warnings


def likelihood_samples(
    score_file: ScoreFile, labels: ReferenceLabels, min_cluster_gap: int
) -> tuple[np.ndarray, np.ndarray]:
    """(f+ scores, f_HN scores) of one sequence's top-M retrieval stream (see the module docstring)."""
    check_pairing(score_file, labels)
    db_idx = score_file.topm_idx
    query_idx = np.broadcast_to(np.arange(len(db_idx))[:, None], db_idx.shape)
    positive, hard_negative = likelihood_sample_masks(
        labels, query_idx, db_idx, db_idx >= 0, min_cluster_gap=min_cluster_gap
    )
    return score_file.topm_score[positive].astype(np.float64), score_file.topm_score[hard_negative].astype(np.float64)


def generic_null_samples(
    score_file: ScoreFile, labels: ReferenceLabels, max_samples: int, rng: np.random.Generator
) -> np.ndarray:
    """Valid scores of reference-negative cluster pairs among the file's null pairs (the full matrix, or the
    stored sample: :meth:`qcsa.scores.storage.ScoreFile.null_pairs`), at most ``max_samples`` drawn uniformly."""
    check_pairing(score_file, labels)
    q, t = score_file.null_pairs()
    clusters = labels.cluster_id
    negative = ~labels.is_positive(clusters[q], clusters[t])
    q, t = q[negative], t[negative]
    if len(q) > max_samples:
        keep = np.sort(rng.choice(len(q), size=max_samples, replace=False))
        q, t = q[keep], t[keep]
    return score_file.values(q, t).astype(np.float64)


def check_pairing(score_file: ScoreFile, labels: ReferenceLabels) -> None:
    """ValueError unless the score file is within-sequence and has one row per labelled keyframe."""
    if score_file.is_cross_sequence:
        raise ValueError(f"{score_file.descriptor}/{score_file.query_seq}: calibration needs within-sequence scores")
    if labels.n_keyframes != score_file.n_queries:
        raise ValueError(
            f"{score_file.descriptor}/{score_file.query_seq}: labels for {labels.n_keyframes} keyframes, "
            f"scores for {score_file.n_queries}"
        )


# --------------------------------------------------------------------------- segments on calibration sequences


def path_classes(paths: SegmentPaths, labels: ReferenceLabels, *, min_pairs: int, max_gap: int) -> np.ndarray:
    """(N, M, S, n_max) int8 :class:`OverlapClass` of every path (entry h - 1: horizon h), -1 where none.

    Horizons are classified longest first. Cutting a path shorter never adds a matched cluster pair, so a clear
    hard negative at horizon h is one at every shorter horizon and is not classified again.
    """
    classes = np.full(paths.exists.shape, -1, dtype=np.int8)
    by_path = classes.reshape(-1, paths.n_max)  # a view: one row per path
    hard_negative = np.zeros(len(by_path), dtype=bool)
    for h in range(paths.n_max, paths.n_min - 1, -1):
        query_idx, db_idx, valid = path_positions(paths, h)
        exists = valid[:, 0]
        by_path[exists & hard_negative, h - 1] = OverlapClass.HARD_NEGATIVE
        todo = exists & ~hard_negative
        if not todo.any():
            continue
        label, _ = classify_overlap(
            labels, query_idx[todo], db_idx[todo], valid[todo], min_pairs=min_pairs, max_gap=max_gap
        )
        by_path[todo, h - 1] = label
        hard_negative[todo] = label == OverlapClass.HARD_NEGATIVE
    return classes


def hard_negative_query_maxima(scores: np.ndarray, classes: np.ndarray) -> np.ndarray:
    """Per query with at least one clear hard-negative path, the largest T over those paths (unsorted)."""
    masked = np.where(classes == OverlapClass.HARD_NEGATIVE, scores, -np.inf).reshape(len(scores), -1)
    maxima = masked.max(axis=1)
    return maxima[np.isfinite(maxima)]


def pair_statistics(scores: np.ndarray, classes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, M) best T of each candidate pair over directions and horizons, and the class of that best path.

    Pairs without any path get -inf and class -1.
    """
    n, n_m = scores.shape[:2]
    flat = scores.reshape(n, n_m, -1)
    best = np.argmax(flat, axis=2)
    statistic = np.take_along_axis(flat, best[..., None], axis=2)[..., 0]
    best_class = np.take_along_axis(classes.reshape(n, n_m, -1), best[..., None], axis=2)[..., 0]
    return statistic, np.where(np.isfinite(statistic), best_class, -1).astype(np.int8)


# --------------------------------------------------------------------------- finite-sample quantiles


def conformal_rank(n: int, level: float) -> int:
    """r = ceil((n + 1) * level), computed exactly (the level is read as the decimal it prints as)."""
    if n < 0 or not 0.0 < level < 1.0:
        raise ValueError(f"need n >= 0 and 0 < level < 1, got n={n}, level={level}")
    return math.ceil((n + 1) * Fraction(repr(float(level))))


def order_statistic_boundary(sorted_values: np.ndarray, level: float) -> float:
    """The r-th smallest value, r = :func:`conformal_rank` (n, level); +inf when r > n (nothing triggers)."""
    r = conformal_rank(len(sorted_values), level)
    return float(sorted_values[r - 1]) if r <= len(sorted_values) else math.inf


# --------------------------------------------------------------------------- one fold


_FOLD_KEYS = (
    "test_seq", "calibration_seqs", "horizon", "query_maxima", "pair_statistics", "warnings",
    *(f"{p}_{k}" for p in ("hn", "generic") for k in ("grid", "llr", "log_positive", "log_null", "counts", "valid")),
)


@dataclass(frozen=True, eq=False)
class FoldCalibration:
    """``calibration/{descriptor}/h{n_min}-{n_max}/fold-{test_seq}.npz``: everything fitted without ``test_seq``.

    ``hard_negative_llr`` is QCSA's map (f+ vs f_HN), ``generic_llr`` the Stage 1
    map (f+ vs the generic non-loop null). ``query_maxima`` are the sorted
    hard-negative query maxima, ``pair_statistics`` the sorted Stage 3
    hard-negative pair statistics. ``warnings`` repeat what was logged.
    ``descriptor``, ``exclusion``, ``top_m`` and ``directions`` are the settings of the score files it was
    fitted on ("", None: not recorded, a file written before they were).
    """

    test_seq: str
    calibration_seqs: tuple[str, ...]
    horizon: tuple[int, int]
    hard_negative_llr: LlrMap
    generic_llr: LlrMap
    query_maxima: np.ndarray
    pair_statistics: np.ndarray
    warnings: tuple[str, ...]
    descriptor: str = ""
    exclusion: int | None = None
    top_m: int | None = None
    directions: tuple[int, ...] | None = None

    def query_boundary(self, delta: float) -> float:
        """a_delta (Eq. 8): +inf when the map is invalid or r > n_cal."""
        if not self.hard_negative_llr.valid:
            return math.inf
        return order_statistic_boundary(self.query_maxima, 1.0 - delta)

    def pair_boundary(self, gamma: float) -> float:
        """Stage 3's pair-level boundary: the finite-sample gamma quantile of the pair statistics."""
        if not self.hard_negative_llr.valid:
            return math.inf
        return order_statistic_boundary(self.pair_statistics, gamma)

    def save(self, path: str | Path) -> None:
        """Write the fold atomically (.npz)."""
        arrays = {
            "test_seq": np.array(self.test_seq),
            "calibration_seqs": np.array(self.calibration_seqs, dtype=str),
            "horizon": np.array(self.horizon, dtype=np.int64),
            "query_maxima": self.query_maxima,
            "pair_statistics": self.pair_statistics,
            "warnings": np.array(self.warnings, dtype=str),
            "descriptor": np.array(self.descriptor),
        }
        for key in ("exclusion", "top_m", "directions"):
            if getattr(self, key) is not None:
                arrays[key] = np.array(getattr(self, key), dtype=np.int64)
        for prefix, llr_map in (("hn", self.hard_negative_llr), ("generic", self.generic_llr)):
            arrays |= {
                f"{prefix}_grid": llr_map.grid,
                f"{prefix}_llr": llr_map.llr,
                f"{prefix}_log_positive": llr_map.log_positive,
                f"{prefix}_log_null": llr_map.log_null,
                f"{prefix}_counts": np.array([llr_map.n_positive, llr_map.n_null], dtype=np.int64),
                f"{prefix}_valid": np.array(llr_map.valid),
            }
        with atomic_write(path) as handle:
            np.savez_compressed(handle, **arrays)

    @classmethod
    def load(cls, path: str | Path) -> "FoldCalibration":
        """Read a fold file; errors name the file and the key."""
        arrays = read_npz(path, "calibration file", _FOLD_KEYS, CalibrationFormatError)
        for key in ("query_maxima", "pair_statistics"):
            if arrays[key].ndim != 1 or (np.diff(arrays[key]) < 0).any():
                raise CalibrationFormatError(f"{path}: '{key}' must be a sorted 1-D array")

        def llr_map(prefix: str) -> LlrMap:
            curves = [arrays[f"{prefix}_{k}"] for k in ("grid", "llr", "log_positive", "log_null")]
            if curves[0].ndim != 1 or any(c.shape != curves[0].shape for c in curves):
                raise CalibrationFormatError(f"{path}: the '{prefix}_*' curves must be 1-D arrays of one length")
            n_positive, n_null = (int(v) for v in arrays[f"{prefix}_counts"])
            return LlrMap(*curves, n_positive, n_null, bool(arrays[f"{prefix}_valid"]))

        return cls(
            test_seq=str(arrays["test_seq"]),
            calibration_seqs=tuple(str(s) for s in arrays["calibration_seqs"]),
            horizon=tuple(int(v) for v in arrays["horizon"]),
            hard_negative_llr=llr_map("hn"),
            generic_llr=llr_map("generic"),
            query_maxima=arrays["query_maxima"].astype(np.float64),
            pair_statistics=arrays["pair_statistics"].astype(np.float64),
            warnings=tuple(str(w) for w in arrays["warnings"]),
            descriptor=str(arrays["descriptor"]) if "descriptor" in arrays else "",
            exclusion=int(arrays["exclusion"]) if "exclusion" in arrays else None,
            top_m=int(arrays["top_m"]) if "top_m" in arrays else None,
            directions=tuple(int(v) for v in arrays["directions"]) if "directions" in arrays else None,
        )


@dataclass(frozen=True, eq=False)
class CalibrationSequence:
    """What one sequence contributes to the folds it calibrates: its scores, labels and candidate paths."""

    name: str
    score_file: ScoreFile
    labels: ReferenceLabels
    paths: SegmentPaths
    classes: np.ndarray  # path_classes(paths, labels)


def calibration_samples(
    score_file: ScoreFile,
    labels: ReferenceLabels,
    *,
    labels_config: LabelsConfig,
    generic_null_max_samples: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One sequence's (f+, f_HN, generic null) scores, whatever the horizon.

    ``labels_config`` gives the hard-negative cluster gap; the generic null draws
    at most ``generic_null_max_samples`` scores with ``rng``.
    """
    positive, hard_negative = likelihood_samples(score_file, labels, labels_config.hard_negative_min_cluster_gap)
    return positive, hard_negative, generic_null_samples(score_file, labels, generic_null_max_samples, rng)


def calibration_sequence(
    name: str,
    score_file: ScoreFile,
    labels: ReferenceLabels,
    *,
    directions: list[int],
    horizon: tuple[int, int],
    labels_config: LabelsConfig,
) -> CalibrationSequence:
    """One sequence's candidate paths at ``horizon`` with their overlap classes (``labels_config``'s rule)."""
    paths = segment_paths(score_file.topm_idx, directions, horizon, score_file.exclusion)
    classes = path_classes(
        paths, labels, min_pairs=labels_config.overlap_min_pairs, max_gap=labels_config.overlap_max_gap
    )
    return CalibrationSequence(name, score_file, labels, paths, classes)


def fold_summary(fold: FoldCalibration, gamma: float) -> str:
    """One log line on a fold: its hard-negative query maxima, pair statistics and the Stage 3 boundary."""
    maxima = fold.query_maxima
    median, p70 = (np.median(maxima), np.quantile(maxima, 0.7)) if len(maxima) else (np.nan, np.nan)
    return (
        f"fold {fold.test_seq}: n_cal {len(maxima)} hard-negative query maxima (median {median:.3f}, 70th "
        f"percentile {p70:.3f}), {len(fold.pair_statistics)} pair statistics, pair boundary(gamma {gamma:.2f}) = "
        f"{fold.pair_boundary(gamma):.3f}"
    )


NO_EVIDENCE = ": no LLR evidence"


def no_evidence_summary(warnings: Mapping[str, Sequence[str]]) -> str | None:
    """One console line on the LLR maps a calibration job fitted without evidence (``warnings``: each fold's
    label, e.g. "h5-11 fold t01", to its warnings), or None when every map had its samples."""
    found = [f"{label}: {warning.removesuffix(NO_EVIDENCE)}" for label, fold_warnings in warnings.items()
             for warning in fold_warnings if warning.endswith(NO_EVIDENCE)]  # fmt: skip
    if not found:
        return None
    return (f"{len(found)} LLR maps without evidence ({found[0]}{'; ...' if len(found) > 1 else ''}): QCSA admits "
            "nothing where a fold's hard-negative map has none (too few reference loops in its calibration "
            "sequences)")  # fmt: skip


def segment_statistics(sequence: CalibrationSequence, llr_map: LlrMap) -> tuple[np.ndarray, np.ndarray]:
    """(hard-negative query maxima, hard-negative pair statistics) of one calibration sequence under a map."""
    pair_llr = llr_map(pair_values(sequence.paths, sequence.score_file.values))
    scores = path_scores(sequence.paths, pair_llr)
    statistic, best_class = pair_statistics(scores, sequence.classes)
    return hard_negative_query_maxima(scores, sequence.classes), statistic[best_class == OverlapClass.HARD_NEGATIVE]


@dataclass(frozen=True, eq=False)
class FoldMaps:
    """The two LLR maps of a fold, fitted on the scores of ``calibration_seqs``: they do not depend on the
    horizon, so one fit serves every horizon's fold of the same held-out sequence."""

    calibration_seqs: tuple[str, ...]
    hard_negative: LlrMap
    generic: LlrMap
    warnings: tuple[str, ...]


def fit_fold_maps(
    calibration_seqs: list[str],
    samples: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
    *,
    clip: tuple[float, float],
    grid_points: int,
    min_samples: int,
    min_bandwidth_fraction: float,
) -> FoldMaps:
    """QCSA's map (f+ vs f_HN) and Stage 1's (f+ vs the generic null) on the pooled samples of the named
    sequences (``samples`` maps each to its (f+, f_HN, generic null) scores, :func:`calibration_samples`)."""
    if not calibration_seqs:
        raise ValueError("no calibration sequences (LOSO needs at least two in config key 'sequences')")
    pooled = (np.concatenate([samples[name][k] for name in calibration_seqs]) for k in range(3))
    positive, hard_negative, generic = pooled
    fit = dict(
        clip=clip, grid_points=grid_points, min_samples=min_samples, min_bandwidth_fraction=min_bandwidth_fraction
    )
    hn_map, hn_warnings = fit_llr_map(positive, hard_negative, **fit)
    generic_map, generic_warnings = fit_llr_map(positive, generic, **fit)
    warnings = [f"hard-negative map: {w}" for w in hn_warnings] + [f"generic map: {w}" for w in generic_warnings]
    return FoldMaps(tuple(calibration_seqs), hn_map, generic_map, tuple(warnings))


def calibrate_fold(
    test_seq: str, calibration: list[CalibrationSequence], maps: FoldMaps, *, horizon: tuple[int, int]
) -> FoldCalibration:
    """The fold of ``test_seq`` at ``horizon``: ``maps`` fitted on the ``calibration`` sequences (their paths
    at that horizon), and the hard-negative query maxima and pair statistics under QCSA's map."""
    names = tuple(sequence.name for sequence in calibration)
    if test_seq in names:
        raise ValueError(f"fold {test_seq}: the test sequence must not calibrate itself")
    if not calibration:
        raise ValueError(f"fold {test_seq}: no calibration sequences (LOSO needs two in config key 'sequences')")
    if names != maps.calibration_seqs:
        raise ValueError(f"fold {test_seq}: the maps were fitted on {maps.calibration_seqs}, not on {names}")
    maxima, statistics = [], []
    for sequence in calibration:
        seq_maxima, seq_statistics = segment_statistics(sequence, maps.hard_negative)
        maxima.append(seq_maxima)
        statistics.append(seq_statistics)
    query_maxima = np.sort(np.concatenate(maxima))
    warnings = list(maps.warnings)
    if len(query_maxima) == 0:
        warnings.append("no calibration query has a clear hard-negative segment: no query will trigger")
    return FoldCalibration(
        test_seq=test_seq,
        calibration_seqs=names,
        horizon=(int(horizon[0]), int(horizon[1])),
        hard_negative_llr=maps.hard_negative,
        generic_llr=maps.generic,
        query_maxima=query_maxima,
        pair_statistics=np.sort(np.concatenate(statistics)),
        warnings=tuple(warnings),
        descriptor=calibration[0].score_file.descriptor,
        exclusion=int(calibration[0].score_file.exclusion),
        top_m=int(calibration[0].score_file.topm_idx.shape[1]),
        directions=tuple(int(s) for s in calibration[0].paths.directions),
    )


#: ``test_seq`` of the calibration fitted on every evaluation sequence (no sequence held out).
ALL_SEQUENCES = "all"


def calibrate_all(
    calibration: list[CalibrationSequence], maps: FoldMaps, *, horizon: tuple[int, int]
) -> FoldCalibration:
    """:func:`calibrate_fold` on every sequence of ``calibration`` (``test_seq`` :data:`ALL_SEQUENCES`)."""
    return calibrate_fold(ALL_SEQUENCES, calibration, maps, horizon=horizon)


def calibrate_loso(
    data: dict[str, tuple[ScoreFile, ReferenceLabels]],
    horizons: dict[str, tuple[int, int]],
    *,
    directions: list[int],
    labels_config: LabelsConfig,
    generic_null_max_samples: int,
    rng: np.random.Generator,
    **fit,
) -> tuple[dict[tuple[str, str], FoldCalibration], dict[str, FoldCalibration]]:
    """Every LOSO fold of one descriptor at every named horizon, ``{(horizon name, test_seq): fold}``, and the
    calibration on all sequences per horizon, ``{horizon name: calibration}``.

    ``data`` maps each evaluation sequence, in calibration order (the order of the generic-null draws with
    ``rng``), to its score file and labels; ``fit`` are :func:`fit_fold_maps`'s KDE settings. Each fold's
    maps are fitted once and serve every horizon.
    """
    samples = {
        seq: calibration_samples(
            score_file, labels, labels_config=labels_config, generic_null_max_samples=generic_null_max_samples, rng=rng
        )
        for seq, (score_file, labels) in data.items()
    }
    paths = {
        (name, seq): calibration_sequence(
            seq, *data[seq], directions=directions, horizon=horizon, labels_config=labels_config
        )
        for name, horizon in horizons.items()
        for seq in data
    }
    folds, library = {}, {}
    for test_seq in [*data, ALL_SEQUENCES]:
        others = [seq for seq in data if seq != test_seq]
        maps = fit_fold_maps(others, samples, **fit)
        for name, horizon in horizons.items():
            fold = calibrate_fold(test_seq, [paths[name, seq] for seq in others], maps, horizon=horizon)
            if test_seq == ALL_SEQUENCES:
                library[name] = fold
            else:
                folds[name, test_seq] = fold
    return folds, library
