"""ScanContext++ (Kim, Choi & Kim, T-RO 2022): max-height contexts, column-cosine distance.

Variant (defaults reproduce the de-facto reference, the C++ ``Scancontext``
polar context, with ``context="polar"``, ``search_ratio=0.1``, ``augment=1``):

* Polar context (PC): ``rings`` x ``sectors`` bins within ``max_radius_m``;
  ring = ceil(r / max_radius_m * rings), sector = ceil(theta / 360 deg * sectors)
  (1-based and clamped, theta = atan2(y, x) in [0, 360) deg), as in C++. Points
  beyond ``max_radius_m`` are dropped (C++; Matlab clamps them into the last
  ring). Bin value = max height above the floor, z + ``height_offset_m``
  (metres); empty bins 0; negative maxima are kept (C++). The cloud is not
  down-sampled and no minimum point count per bin is applied (Matlab's rule).
* Distance: for the database context shifted by s columns,
  d_s = 1 - mean cosine over the columns non-empty in both contexts (1 if there
  is none). s is searched within +-round(0.5 * search_ratio * columns) of the
  sector-key alignment (argmin over all circular shifts of the L2 distance
  between the column means), as in C++ (SEARCH_RATIO 0.1: +-3 of 60); if that
  window spans every column, all shifts are searched. Scores lie in [0, 2]
  (0 = identical up to the shift).
* The ring key (row means), which the reference uses to preselect KD-tree
  candidates, is not used: the score matrix evaluates every pair exactly.
* Cartesian context (CC, ``context="cartesian"``, T-RO): rows = x bins over
  (-cart_x_max_m, cart_x_max_m), columns = y bins over (-cart_y_max_m,
  cart_y_max_m), uniform cells (the T-RO code's double-width centre cell is
  not reproduced). Same values and distance; the column shift is then a
  lateral offset (not reported), and the yaw estimate is 0, the CC assuming a
  common heading, or pi for the rotated archive variant below.
* Archive augmentation (``augment`` > 1, T-RO): each scan is also described
  from moved roots, and a pair scores the minimum over the database variants
  (a query uses its first variant). Polar: roots (0, 0), (0, -L), (0, +L),
  (-L, -L), (+L, -L), (-L, +L), (+L, +L) with L = ``shift_m`` metres, the
  first ``augment`` of them. Cartesian: the scan itself and the scan rotated by
  180 degrees (for reverse revisits; a lateral root shift is already a column
  shift).

Descriptor array: float32 (augment, rows, columns).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Literal

import numpy as np
from pydantic import Field, NonNegativeFloat, PositiveFloat, PositiveInt, validate_call

from qcsa.descriptors.base import Descriptor, as_points, check_stack
from qcsa.descriptors.correlation import chunks, correlate, rows_per_block, shift_to_yaw, spectra
from qcsa.poses import wrap_angle

if TYPE_CHECKING:  # torch is imported where it is used (a config check imports this module)
    import torch

#: Root shifts of the polar archive augmentation in units of ``shift_m`` (T-RO order).
POLAR_ROOTS = ((0, 0), (0, -1), (0, 1), (-1, -1), (1, -1), (-1, 1), (1, 1))


class ScanContextPP(Descriptor):
    """Polar or Cartesian max-height context with sector-key-aligned column-cosine distance."""

    label = "ScanContext++"

    @validate_call
    def __init__(
        self,
        *,
        context: Literal["polar", "cartesian"],
        rings: PositiveInt,
        sectors: PositiveInt,
        max_radius_m: PositiveFloat,
        cart_rows: PositiveInt,
        cart_cols: PositiveInt,
        cart_x_max_m: PositiveFloat,
        cart_y_max_m: PositiveFloat,
        search_ratio: Annotated[float, Field(gt=0, le=1)],
        augment: PositiveInt,
        shift_m: NonNegativeFloat,
        height_offset_m: float,
    ):
        variants = len(POLAR_ROOTS) if context == "polar" else 2
        if augment > variants:
            raise ValueError(f"augment must be at most {variants} for the {context} context, got {augment}")
        self.context = context
        self.rings, self.sectors, self.max_radius_m = rings, sectors, max_radius_m
        self.cart_rows, self.cart_cols = cart_rows, cart_cols
        self.cart_x_max_m, self.cart_y_max_m = cart_x_max_m, cart_y_max_m
        self.augment, self.shift_m, self.height_offset_m = augment, shift_m, height_offset_m
        grid = (rings, sectors) if context == "polar" else (cart_rows, cart_cols)
        self.shape = (augment, *grid)
        self.columns = grid[1]
        half_window = int(np.floor(0.5 * search_ratio * self.columns + 0.5))
        self.window = None if 2 * half_window + 1 >= self.columns else half_window

    # ------------------------------------------------------------------ description

    def compute(self, points: np.ndarray) -> np.ndarray:
        """(augment, rows, columns) float32 contexts; variant 0 is the scan as recorded."""
        xyz = as_points(points)
        x, y, height = xyz[:, 0], xyz[:, 1], xyz[:, 2] + self.height_offset_m
        if self.context == "polar":
            variants = [
                self._polar(x - dx * self.shift_m, y - dy * self.shift_m, height)
                for dx, dy in POLAR_ROOTS[: self.augment]
            ]
        else:
            variants = [self._cartesian(x, y, height), self._cartesian(-x, -y, height)][: self.augment]
        return np.stack(variants).astype(np.float32)

    def _polar(self, x: np.ndarray, y: np.ndarray, height: np.ndarray) -> np.ndarray:
        radius = np.hypot(x, y)
        keep = (radius > 0) & (radius <= self.max_radius_m)
        ring = np.clip(np.ceil(radius[keep] / self.max_radius_m * self.rings), 1, self.rings).astype(np.int64) - 1
        theta = np.mod(np.degrees(np.arctan2(y[keep], x[keep])), 360.0)
        sector = np.clip(np.ceil(theta / 360.0 * self.sectors), 1, self.sectors).astype(np.int64) - 1
        return _max_grid(ring * self.sectors + sector, height[keep], (self.rings, self.sectors))

    def _cartesian(self, x: np.ndarray, y: np.ndarray, height: np.ndarray) -> np.ndarray:
        keep = (np.abs(x) < self.cart_x_max_m) & (np.abs(y) < self.cart_y_max_m)
        row = np.floor((x[keep] / self.cart_x_max_m + 1.0) * 0.5 * self.cart_rows).astype(np.int64)
        col = np.floor((y[keep] / self.cart_y_max_m + 1.0) * 0.5 * self.cart_cols).astype(np.int64)
        row = np.clip(row, 0, self.cart_rows - 1)
        col = np.clip(col, 0, self.cart_cols - 1)
        return _max_grid(row * self.cart_cols + col, height[keep], (self.cart_rows, self.cart_cols))

    # ------------------------------------------------------------------ distances

    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q, D) float32 distances in [0, 2] and yaw (radians); see the module docstring."""
        import torch

        queries = check_stack(queries, self.shape, "ScanContextPP queries")[:, 0].astype(np.float64)
        database = check_stack(database, self.shape, "ScanContextPP database").astype(np.float64)
        n_query, n_db, variants, columns = len(queries), len(database), self.augment, self.columns
        flat_db = database.reshape(n_db * variants, *self.shape[1:])
        q_unit, q_valid = _unit_columns(queries)
        d_unit, d_valid = _unit_columns(flat_db)
        d_spectra = spectra(d_unit), spectra(d_valid[:, None, :]), spectra(flat_db.mean(axis=1)[:, None, :])
        q_spectra = spectra(q_unit), spectra(q_valid[:, None, :]), spectra(queries.mean(axis=1)[:, None, :])
        d_key_norm = torch.from_numpy((flat_db.mean(axis=1) ** 2).sum(axis=1)).float()
        q_key_norm = torch.from_numpy((queries.mean(axis=1) ** 2).sum(axis=1)).float()
        scores = np.empty((n_query, n_db), dtype=np.float32)
        shifts = np.empty((n_query, n_db), dtype=np.int64)
        winner = np.empty((n_query, n_db), dtype=np.int64)
        block = rows_per_block(n_db * variants * columns * 4 * 6)
        for rows in chunks(n_query, block):
            cosine_sum = correlate(q_spectra[0][:, rows], d_spectra[0], columns)
            comparable = torch.round(correlate(q_spectra[1][:, rows], d_spectra[1], columns))
            distance = torch.where(comparable > 0, 1.0 - cosine_sum / comparable.clamp(min=1.0), 1.0)
            if self.window is None:
                best, shift = distance.min(dim=0)
            else:
                key_product = correlate(q_spectra[2][:, rows], d_spectra[2], columns)
                key_distance = q_key_norm[rows, None] + d_key_norm[None, :] - 2.0 * key_product
                candidates = _window(key_distance.argmin(dim=0), self.window, columns)
                best, position = torch.gather(distance, 0, candidates).min(dim=0)
                shift = torch.gather(candidates, 0, position[None])[0]
            best = best.reshape(-1, n_db, variants)
            value, variant = best.min(dim=2)
            scores[rows] = value.clamp(min=0.0).numpy()
            winner[rows] = variant.numpy()
            shifts[rows] = torch.gather(shift.reshape(-1, n_db, variants), 2, variant[..., None])[..., 0].numpy()
        return scores, self._yaw(shifts, winner)

    def _yaw(self, shift: np.ndarray, variant: np.ndarray) -> np.ndarray:
        if self.context == "polar":
            return shift_to_yaw(shift, self.columns)
        return wrap_angle(np.pi * variant)

    def pair_distance(self, query: np.ndarray, candidate: np.ndarray) -> tuple[float, float]:
        """Distance and yaw of one pair by explicit loops over variants and shifts (reference for tests)."""
        q = np.asarray(query, dtype=np.float64)[0]
        best, best_shift, best_variant = np.inf, 0, 0
        for variant, c in enumerate(np.asarray(candidate, dtype=np.float64)):
            if self.window is None:
                trials = range(self.columns)
            else:
                q_key, c_key = q.mean(axis=0), c.mean(axis=0)
                key = [np.linalg.norm(q_key - np.roll(c_key, -s)) for s in range(self.columns)]
                aligned = int(np.argmin(key))
                trials = [(aligned + o) % self.columns for o in range(-self.window, self.window + 1)]
            for s in trials:
                shifted = np.roll(c, -s, axis=1)
                q_norm, c_norm = np.linalg.norm(q, axis=0), np.linalg.norm(shifted, axis=0)
                both = (q_norm > 0) & (c_norm > 0)
                cosine = (q[:, both] * shifted[:, both]).sum(axis=0) / (q_norm[both] * c_norm[both])
                distance = 1.0 - cosine.mean() if both.any() else 1.0
                if distance < best:
                    best, best_shift, best_variant = distance, s, variant
        return float(best), float(self._yaw(np.array(best_shift), np.array(best_variant)))


def _max_grid(index: np.ndarray, values: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Max of ``values`` per flat bin ``index`` on a grid of ``shape``; empty bins 0."""
    grid = np.full(shape[0] * shape[1], -np.inf)
    np.maximum.at(grid, index, values)
    grid[np.isneginf(grid)] = 0.0
    return grid.reshape(shape)


def _unit_columns(contexts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(N, R, C) contexts -> columns scaled to unit norm (zero if empty) and (N, C) float non-empty mask."""
    norms = np.linalg.norm(contexts, axis=1)
    valid = norms > 0
    return contexts / np.where(valid, norms, 1.0)[:, None, :], valid.astype(np.float64)


def _window(centre: torch.Tensor, half_width: int, columns: int) -> torch.Tensor:
    """(2 w + 1, ...) shifts centre - w .. centre + w (mod columns), in that order."""
    import torch

    offsets = torch.arange(-half_width, half_width + 1).reshape(-1, *([1] * centre.ndim))
    return torch.remainder(centre[None] + offsets, columns)
