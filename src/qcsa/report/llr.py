"""Figure per descriptor: the LOSO likelihoods f+ and f_HN and the clipped LLR map of every fold."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from qcsa.calibration import FoldCalibration  # noqa: E402


def plot_llr_maps(descriptor: str, folds: list[FoldCalibration], path: str | Path) -> None:
    """Left: f+ (solid) and f_HN (dashed) densities per fold; right: the clipped LLR l(x) per fold."""
    fig, (densities, llr) = plt.subplots(1, 2, figsize=(10, 3.5), constrained_layout=True)
    for i, fold in enumerate(folds):
        llr_map = fold.hard_negative_llr
        if not llr_map.valid:
            continue
        color = f"C{i}"
        densities.plot(llr_map.grid, np.exp(llr_map.log_positive), color=color, label=f"fold {fold.test_seq}")
        densities.plot(llr_map.grid, np.exp(llr_map.log_null), color=color, linestyle="--")
        llr.plot(llr_map.grid, llr_map.llr, color=color)
    densities.set_xlabel("descriptor score (lower = stronger agreement)")
    densities.set_ylabel("density (solid f+, dashed f_HN)")
    densities.legend(fontsize=7)
    llr.axhline(0.0, color="grey", linewidth=0.5)
    llr.set_xlabel("descriptor score")
    llr.set_ylabel("clipped LLR")
    fig.suptitle(f"{descriptor}: LOSO likelihoods and LLR maps")
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
