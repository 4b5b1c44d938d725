"""The retrieval table (top-1 quality and cost per descriptor and sequence) and the score-distribution figure.

The LaTeX table (tracked in git) holds only what a rerun reproduces bit for bit; the timing columns
(extraction ms/scan, score-matrix seconds) depend on the machine and its load, so they are in the CSV only.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from qcsa.calibration import likelihood_samples  # noqa: E402
from qcsa.labels import ReferenceLabels  # noqa: E402
from qcsa.report.tables import Column, escape_latex  # noqa: E402
from qcsa.scores.retrieval import retrieval_quality  # noqa: E402
from qcsa.scores.storage import ScoreFile  # noqa: E402

RETRIEVAL_COLUMNS = [
    Column("descriptor", "Descriptor", "l"),
    Column("seq", "Seq.", "l"),
    Column("revisit_queries", "Revisit q.", "r", "{:d}"),
    Column("recall_at_1", "Recall@1", "r", "{:.3f}"),
    Column("wrong_far_top1", "Far top-1", "r", "{:.3f}"),
]


def retrieval_row(
    score_file: ScoreFile,
    positions_xy: np.ndarray,
    extract_ms_per_scan: float,
    score_matrix_s: float,
    revisit_radius_m: float,
    wrong_far_m: float,
) -> dict:
    """One table row: top-1 quality of a within-sequence score file against the (N, 2) reference positions.

    Recall@1 and the wrong-far rate are over the queries with a true revisit
    (a keyframe beyond the exclusion within ``revisit_radius_m``, any heading);
    see :func:`qcsa.scores.retrieval.retrieval_quality`.
    """
    if score_file.is_cross_sequence:
        raise ValueError(f"{score_file.descriptor}: the retrieval table needs a within-sequence score file")
    if len(positions_xy) != score_file.n_queries:
        raise ValueError(
            f"{score_file.descriptor}/{score_file.query_seq}: {score_file.n_queries} scored keyframes "
            f"but {len(positions_xy)} reference positions"
        )
    quality = retrieval_quality(
        positions_xy, score_file.topm_idx[:, 0], score_file.exclusion, revisit_radius_m, wrong_far_m
    )
    return {
        "descriptor": score_file.descriptor,
        "seq": score_file.query_seq,
        "revisit_queries": quality.revisit_queries,
        "recall_at_1": quality.recall_at_1,
        "wrong_far_top1": quality.wrong_far_top1,
        "extract_ms_per_scan": extract_ms_per_scan,
        "score_matrix_s": score_matrix_s,
    }


def retrieval_caption(exclusion: int, revisit_radius_m: float, wrong_far_m: float, weights: dict[str, str]) -> str:
    """The LaTeX caption of the retrieval table; ``weights`` names the checkpoint each learned family used."""
    return (
        "Top-1 retrieval per descriptor and sequence over the queries with a true revisit (an older "
        f"keyframe beyond the {exclusion}-frame exclusion within {revisit_radius_m:g}\\,m). "
        f"Far top-1: share of those queries whose top-1 lies more than {wrong_far_m:g}\\,m away. "
        "All: rates pooled over the queries. Extraction and score-matrix times are in the run's "
        "retrieval.csv (they depend on the machine)."
        + "".join(f" Weights of {escape_latex(d)}: {escape_latex(w)}." for d, w in weights.items())
    )


def retrieval_summary(rows: pd.DataFrame) -> pd.DataFrame:
    """Per descriptor, seq "All": rates pooled over revisit queries, mean extraction time, total score time."""
    summaries = []
    for descriptor, group in rows.groupby("descriptor", sort=False):
        weight = group["revisit_queries"].to_numpy(dtype=np.float64)
        pooled = {
            key: float(np.average(group[key], weights=weight)) if weight.sum() > 0 else float("nan")
            for key in ("recall_at_1", "wrong_far_top1")
        }
        summaries.append(
            {
                "descriptor": descriptor,
                "seq": "All",
                "revisit_queries": int(weight.sum()),
                **pooled,
                "extract_ms_per_scan": float(group["extract_ms_per_scan"].mean()),
                "score_matrix_s": float(group["score_matrix_s"].sum()),
            }
        )
    return pd.DataFrame(summaries, columns=rows.columns)


def score_samples(score_file: ScoreFile, labels: ReferenceLabels, min_cluster_gap: int) -> dict[str, np.ndarray]:
    """Scores of one within-sequence file split the way calibration reads them.

    ``positive`` and ``hard_negative``: top-M scores whose motion-cluster pair
    is reference-positive, or reference-negative with |c_q - c_t| >
    ``min_cluster_gap`` (:func:`qcsa.labels.likelihood_sample_masks`);
    ``reference_loops``: the score of every keyframe-level reference loop pair
    in the valid past, from a dense file only (a "paths" file keeps few of
    them; the key is then absent and the figure says so).
    """
    positive, hard_negative = likelihood_samples(score_file, labels, min_cluster_gap)
    if score_file.storage != "dense":
        return {"positive": positive, "hard_negative": hard_negative}
    q, t = labels.loop_pairs.T
    loops = score_file.values(q, t)
    return {"positive": positive, "hard_negative": hard_negative, "reference_loops": loops[np.isfinite(loops)]}


def plot_score_distributions(descriptor: str, samples: list[dict[str, np.ndarray]], path: str | Path) -> None:
    """Histogram (density) of top-M reference-positive vs hard-negative scores and of all reference loop pairs,
    pooled over the sequences' ``samples`` (from :func:`score_samples`); the reference loop pairs only when
    every sample has them (dense score files)."""
    with_loops = all("reference_loops" in s for s in samples)
    keys = ("positive", "hard_negative", "reference_loops") if with_loops else ("positive", "hard_negative")
    pooled = {key: np.concatenate([s[key] for s in samples]) for key in keys}
    values = np.concatenate(list(pooled.values()))
    fig, ax = plt.subplots(figsize=(5.5, 3.6))
    if len(values):
        bins = np.histogram_bin_edges(values, bins=40)
        styles = {
            "positive": ("top-M, reference-positive", "tab:green", "stepfilled", 0.35),
            "hard_negative": ("top-M, hard negative", "tab:red", "stepfilled", 0.35),
            "reference_loops": ("all reference loop pairs", "k", "step", 1.0),
        }
        for key, (label, colour, kind, alpha) in styles.items():
            if len(pooled.get(key, ())):
                ax.hist(
                    pooled[key],
                    bins=bins,
                    density=True,
                    histtype=kind,
                    color=colour,
                    alpha=alpha,
                    label=f"{label} (n={len(pooled[key])})",
                )
        ax.legend(fontsize=8, title=None if with_loops else "reference loop pairs not kept (scores.storage: paths)",
                  title_fontsize=7)  # fmt: skip
    ax.set_xlabel("score (lower = stronger agreement)")
    ax.set_ylabel("density")
    ax.set_title(f"{descriptor}: score distributions over {len(samples)} sequence(s)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=150)
    plt.close(fig)
