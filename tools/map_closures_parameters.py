"""MapClosures' parameters on the training routes: how many of its closures measure the relative pose right.

For every candidate (local-map length, density-map resolution) the training sequences' local maps are built and
MapClosures run once (qcsa.admission.map_closures, in the map-closures venv); every inlier threshold is then read
off the same closure candidates. A closure is *correct* when its measurement is within the harmful-factor
thresholds of the reference relative pose of its anchors (diagnostics.harmful_error_m / _deg: 1 m, 10 deg), else
*harmful*. Only the configured ``training_sequences`` are read, never the evaluation sequences (issue 34: the values
are chosen on the training routes).

The rule (config/config.yaml states it beside the values): the setting with the most correct minus harmful
closures summed over the training routes; ties to the most correct closures, then to the package's defaults (the
inlier threshold nearest 5, the resolution nearest 0.5 m) and then to the map length nearest 15 m (the package has
no map length; 15 m is issue 34's trial). :func:`ranked` orders the summary by it, the first row is the choice.
MapClosures runs with the fixed std::random_device (qcsa.admission.map_closures), so the sweep is repeatable.

    .venv/bin/python tools/map_closures_parameters.py [--results results/library_sim] [--lengths 10 15 20]
        [--resolutions 0.2 0.3 0.5] [--thresholds 5 8 10 15 20] [--csv out.csv] [--configfile overlay.yaml ...]

The training sequences must exist (e.g. ``snakemake -j2 results/library_sim/sequences/train01/keyframes.parquet``).
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from qcsa.admission.map_closures import integrate_local_maps, run_map_closures
from qcsa.io.scans import ScanStore
from qcsa.io.sequence import load_sequence, planar_poses
from qcsa.poses import reference_relative_poses, relative_pose_error, transform_to_se2

ROOT = Path(__file__).resolve().parents[1]


class CachedScans(ScanStore):
    """A sequence's scans held in memory, so that each candidate re-reads none."""

    def __init__(self, store: ScanStore):
        super().__init__(store.folder)
        self.scans = [np.asarray(store.load(k), dtype=np.float32) for k in range(len(store))]

    def __len__(self) -> int:
        return len(self.scans)

    def load(self, k: int) -> np.ndarray:
        return self.scans[k]


def merged_config(overlays: list[str]) -> dict:
    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    for path in overlays:
        for key, value in (yaml.safe_load(Path(path).read_text()) or {}).items():
            config[key] = {**config[key], **value} if isinstance(value, dict) and key in config else value
    return config


def candidate_rows(seq: str, keyframes: pd.DataFrame, scans: ScanStore, length_m: float, resolution_m: float,
                   limits: tuple[float, float]) -> tuple[pd.DataFrame, int]:  # fmt: skip
    """One row per closure candidate (inliers, measurement error against the reference, correct or not) and the
    number of local maps."""
    maps = integrate_local_maps(keyframes, scans, length_m, resolution_m)
    raw = run_map_closures(maps, resolution_m)
    pairs = np.column_stack([maps.anchor[raw["query_map"]], maps.anchor[raw["reference_map"]]]).astype(np.int64)
    reference = planar_poses(keyframes, "ref")
    measured = transform_to_se2(raw["pose"]).reshape(-1, 3)
    error_m, error_deg = relative_pose_error(measured, reference_relative_poses(reference, pairs))
    return pd.DataFrame(
        {
            "seq": seq,
            "local_map_length_m": length_m,
            "density_map_resolution_m": resolution_m,
            "inliers": raw["inliers"],
            "error_m": error_m,
            "error_deg": error_deg,
            "anchor_distance_m": np.hypot(*(reference[pairs[:, 0], :2] - reference[pairs[:, 1], :2]).T),
            "correct": (error_m < limits[0]) & (error_deg < limits[1]),
        }
    ), len(maps)


def summary(candidates: pd.DataFrame, maps: pd.Series, thresholds: list[int]) -> pd.DataFrame:
    """Per (length, resolution, threshold): local maps, closures kept, correct and harmful ones, precision.

    ``maps``: the number of local maps per (length, resolution), summed over the sequences."""
    rows = []
    for (length, resolution), n_maps in maps.items():
        chosen = (candidates["local_map_length_m"] == length) & (candidates["density_map_resolution_m"] == resolution)
        group = candidates[chosen]
        for threshold in thresholds:
            kept = group[group["inliers"] > threshold]
            correct = int(kept["correct"].sum())
            rows.append(
                {
                    "local_map_length_m": length,
                    "density_map_resolution_m": resolution,
                    "inlier_threshold": threshold,
                    "maps": int(n_maps),
                    "closures": len(kept),
                    "correct": correct,
                    "harmful": len(kept) - correct,
                    "precision": correct / len(kept) if len(kept) else float("nan"),
                }
            )
    return pd.DataFrame(rows)


#: The package's defaults (map_closures.config.MapClosuresConfig) and issue 34's trial map length, the tie-breaks.
DEFAULT_THRESHOLD, DEFAULT_RESOLUTION_M, TRIAL_LENGTH_M = 5, 0.5, 15.0


def ranked(summary_rows: pd.DataFrame) -> pd.DataFrame:
    """The summary ordered by the rule of the module docstring (the first row is the choice), with its ``net``."""
    table = summary_rows.assign(net=summary_rows["correct"] - summary_rows["harmful"])
    keys = pd.DataFrame({
        "net": -table["net"],
        "correct": -table["correct"],
        "threshold": (table["inlier_threshold"] - DEFAULT_THRESHOLD).abs(),
        "resolution": (table["density_map_resolution_m"] - DEFAULT_RESOLUTION_M).abs(),
        "length": (table["local_map_length_m"] - TRIAL_LENGTH_M).abs(),
    })  # fmt: skip
    order = np.lexsort([keys[column].to_numpy() for column in reversed(keys.columns)])
    return table.iloc[order].reset_index(drop=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--configfile", nargs="*", default=[], help="config overlays, as for snakemake")
    parser.add_argument("--results", help="results/<dataset> (default: the config's dataset)")
    parser.add_argument("--lengths", type=float, nargs="+", default=[5.0, 10.0, 15.0, 20.0, 30.0])
    parser.add_argument("--resolutions", type=float, nargs="+", default=[0.1, 0.15, 0.2, 0.3, 0.5])
    parser.add_argument("--thresholds", type=int, nargs="+", default=[3, 5, 8, 10, 15, 20])
    parser.add_argument("--csv", help="write every closure candidate to this CSV")
    args = parser.parse_args()
    config = merged_config(args.configfile)
    results = Path(args.results or f"results/{config['dataset']}")
    limits = (config["diagnostics"]["harmful_error_m"], config["diagnostics"]["harmful_error_deg"])
    parts, maps = [], {}
    for seq in config["training_sequences"]:
        sequence = load_sequence(results / "sequences" / seq)
        scans = CachedScans(sequence.scans)
        for length, resolution in itertools.product(args.lengths, args.resolutions):
            rows, maps[(length, resolution, seq)] = candidate_rows(
                seq, sequence.keyframes, scans, length, resolution, limits
            )
            parts.append(rows)
            print(f"{seq} L={length:g} m res={resolution:g} m: {len(rows)} candidates", flush=True)
    candidates = pd.concat(parts, ignore_index=True)
    if args.csv:
        candidates.to_csv(args.csv, index=False)
    map_counts = pd.Series(maps).groupby(level=[0, 1]).sum()
    with pd.option_context("display.width", 160, "display.max_rows", 500):
        table = ranked(summary(candidates, map_counts, args.thresholds))
        print(table.to_string(index=False, float_format="%.3f"))
    best = table.iloc[0]
    routes = len(config["training_sequences"])
    print(f"chosen: local_map_length_m {best['local_map_length_m']:g}, density_map_resolution_m "
          f"{best['density_map_resolution_m']:g}, inlier_threshold {int(best['inlier_threshold'])} "
          f"({int(best['correct'])} correct, {int(best['harmful'])} harmful closures over {routes} training routes)")


if __name__ == "__main__":
    main()
