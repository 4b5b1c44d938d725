"""LiDAR Iris (Wang et al., IROS 2020): bit-coded polar image, LoG-Gabor template, masked Hamming distance.

Variant: the final official C++ code (BigMoWangying/LiDAR-Iris HEAD c2a4d32),
with the deviations marked below.

* Image: ``rows`` x ``columns`` uint8 (80 x 360). Row = floor(r / max_radius_m
  * rows), points beyond ``max_radius_m`` clamped into the last row (HEAD; its
  rows are 1 m over 80 m). Column = floor((atan2(y, x) [deg] + 180) * columns /
  360 + 0.5), wrapped modulo ``columns`` (deviation: HEAD clamps 360 to 359,
  which breaks the circular symmetry). Each point sets bit b = clamp(ceil((h -
  band_bottom_m) / band_height_m), 0, 7) of its pixel, h = z + ``height_offset_m``
  being the height above the floor in metres (HEAD: ceil(z + 5) with z in the
  sensor frame, i.e. 1 m bands from 5 m below the sensor; the older commit's
  elevation-angle bits are not used). The pixel value is the 8-bit code.
* Template: along each image row (the angle axis), ``scales`` LoG-Gabor filters
  of wavelength min_wavelength_px * wavelength_mult**s pixels and bandwidth
  ratio ``sigma_on_f`` on the non-negative half-spectrum (zero at DC and at
  negative frequencies); the inverse DFT without 1/N scaling gives a complex
  response. Template T = [Re > 0 for each scale; Im > 0 for each scale]
  (2 * scales * rows bits per column); mask M = |response| < mask_threshold,
  the same for the Re and Im halves.
* Distance: the column shift is estimated by phase correlation of the raw
  images along the angle axis (cross-power spectrum summed over rows, unit
  magnitude per angular frequency). Deviation: HEAD's log-polar FFTMatch also
  estimates rotation/scale, which can disturb a pure shift. Then the masked
  Hamming distance popcount((T_q xor T_c) and not (M_q or M_c)) / popcount(not
  (M_q or M_c)) is taken at the estimate +- ``shift_window`` columns and
  minimised (1 when no bit is valid). The estimate ranges over every circular
  shift, so reverse revisits need no separate 180-degree pass (HEAD matchNum 1/2).
  Scores lie in [0, 1].

Descriptor array: uint8 (rows + 2 * ceil(2 * scales * rows / 8), columns): the
image, then T and then M packed along the row axis (``np.packbits``).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated

import numpy as np
from pydantic import Field, NonNegativeInt, PositiveFloat, PositiveInt, validate_call

from qcsa.descriptors.base import Descriptor, as_points, check_stack
from qcsa.descriptors.correlation import (
    chunks,
    correlate,
    phase_correlate,
    rows_per_block,
    shift_to_yaw,
)

if TYPE_CHECKING:  # torch is imported where it is used (a config check imports this module)
    import torch

#: Relative magnitude below which a cross-power frequency is dropped in the phase correlation.
PHASE_FLOOR = 1e-5
#: Scans decoded at once when building spectra, and the memory the spectra of both sides may take
#: (bounds memory only).
DECODE_BATCH = 32
SPECTRA_BYTES = 1024 * 2**20


class LidarIris(Descriptor):
    """LiDAR Iris image and LoG-Gabor template; masked Hamming distance at the phase-correlation shift."""

    label = "LiDAR Iris"

    @validate_call
    def __init__(
        self,
        *,
        rows: PositiveInt,
        columns: Annotated[int, Field(ge=2, multiple_of=2)],
        max_radius_m: PositiveFloat,
        height_offset_m: float,
        band_bottom_m: float,
        band_height_m: PositiveFloat,
        scales: PositiveInt,
        min_wavelength_px: PositiveFloat,
        wavelength_mult: PositiveFloat,
        sigma_on_f: Annotated[float, Field(gt=0, lt=1)],
        mask_threshold: PositiveFloat,
        shift_window: NonNegativeInt,
    ):
        self.rows, self.columns, self.max_radius_m = rows, columns, max_radius_m
        self.height_offset_m, self.band_bottom_m, self.band_height_m = height_offset_m, band_bottom_m, band_height_m
        self.scales, self.mask_threshold = scales, mask_threshold
        self.window = None if 2 * shift_window + 1 >= columns else shift_window
        self.bits = 2 * scales * rows
        self.packed_rows = -(-self.bits // 8)
        self.shape = (rows + 2 * self.packed_rows, columns)
        rho = np.arange(columns // 2 + 1) / columns
        rho[0] = 1.0
        wavelengths = min_wavelength_px * wavelength_mult ** np.arange(scales)
        log_gabor = np.exp(-(np.log(rho[None, :] * wavelengths[:, None]) ** 2) / (2.0 * np.log(sigma_on_f) ** 2))
        log_gabor[:, 0] = 0.0
        self.filters = np.zeros((scales, columns))
        self.filters[:, : columns // 2 + 1] = log_gabor

    # ------------------------------------------------------------------ description

    def image(self, points: np.ndarray) -> np.ndarray:
        """(rows, columns) uint8 bit-coded polar image of one scan."""
        xyz = as_points(points)
        radius = np.hypot(xyz[:, 0], xyz[:, 1])
        row = np.minimum(np.floor(radius / self.max_radius_m * self.rows), self.rows - 1).astype(np.int64)
        angle = np.degrees(np.arctan2(xyz[:, 1], xyz[:, 0])) + 180.0
        col = np.mod(np.floor(angle * self.columns / 360.0 + 0.5), self.columns).astype(np.int64)
        height = xyz[:, 2] + self.height_offset_m
        bit = np.clip(np.ceil((height - self.band_bottom_m) / self.band_height_m), 0, 7).astype(np.uint8)
        image = np.zeros(self.rows * self.columns, dtype=np.uint8)
        np.bitwise_or.at(image, row * self.columns + col, np.left_shift(np.uint8(1), bit))
        return image.reshape(self.rows, self.columns)

    def template(self, image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(bits, columns) bool template T and mask M of a (rows, columns) image."""
        spectrum = np.fft.fft(np.asarray(image, dtype=np.float64), axis=1)
        response = np.fft.ifft(spectrum[None] * self.filters[:, None, :], axis=2) * self.columns
        response = response.reshape(self.scales * self.rows, self.columns)
        template = np.concatenate([response.real > 0, response.imag > 0])
        mask = np.abs(response) < self.mask_threshold
        return template, np.concatenate([mask, mask])

    def compute(self, points: np.ndarray) -> np.ndarray:
        """uint8 (rows + 2 * packed rows, columns): image, packed template, packed mask."""
        image = self.image(points)
        template, mask = self.template(image)
        return np.concatenate([image, np.packbits(template, axis=0), np.packbits(mask, axis=0)])

    def _decode(self, descriptors: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(N, rows, cols) images, (N, bits, cols) bool templates and masks of stacked descriptors."""
        image = descriptors[:, : self.rows]
        packed = descriptors[:, self.rows :].reshape(len(descriptors), 2, self.packed_rows, self.columns)
        bits = np.unpackbits(packed, axis=2, count=self.bits).astype(bool)
        return image, bits[:, 0], bits[:, 1]

    # ------------------------------------------------------------------ distances

    def _spectra(self, descriptors: np.ndarray) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Spectra of the images, of the valid template bits as +-1 (0 if masked) and of the valid-bit masks.

        Decoded in batches of DECODE_BATCH scans so that only the spectra stay in memory.
        """
        import torch

        frequencies, n, half = self.columns // 2 + 1, len(descriptors), self.bits // 2
        out = tuple(
            torch.empty((frequencies, n, features), dtype=torch.complex64) for features in (self.rows, self.bits, half)
        )
        for rows in chunks(n, DECODE_BATCH):
            part = descriptors[rows]
            packed = part[:, self.rows :].reshape(len(part), 2, self.packed_rows, self.columns)
            bits = torch.from_numpy(np.unpackbits(packed, axis=2, count=self.bits)).to(torch.int8)
            valid = 1 - bits[:, 1]
            signed = ((2 * bits[:, 0] - 1) * valid).float()
            image = torch.from_numpy(np.ascontiguousarray(part[:, : self.rows])).float()
            for target, features in zip(out, (image, signed, valid[:, :half].float())):
                torch.fft.rfft(features.permute(2, 0, 1), dim=0, out=target[:, rows])
        return out

    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q, D) float32 masked Hamming distances in [0, 1] and yaw (radians).

        The spectra of each side are computed once per call when they fit in
        SPECTRA_BYTES; otherwise the database is processed in chunks, again for
        each block of queries.
        """
        queries = check_stack(queries, self.shape, "LidarIris queries")
        database = check_stack(database, self.shape, "LidarIris database")
        columns, frequencies = self.columns, self.columns // 2 + 1
        scores = np.empty((len(queries), len(database)), dtype=np.float32)
        shifts = np.empty(scores.shape, dtype=np.int64)
        per_scan = frequencies * (self.rows + 1.5 * self.bits) * 8
        db_parts = chunks(len(database), rows_per_block(per_scan, SPECTRA_BYTES / 2))
        resident = self._spectra(database) if len(db_parts) == 1 else None
        for q_part in chunks(len(queries), rows_per_block(per_scan, SPECTRA_BYTES / 2)):
            q_spectra = self._spectra(queries[q_part])
            for db_rows in db_parts:
                d_spectra = resident if resident is not None else self._spectra(database[db_rows])
                pair_bytes = (db_rows.stop - db_rows.start) * (4 * columns * 4 + 2 * frequencies * 8)
                for block in chunks(q_part.stop - q_part.start, rows_per_block(pair_bytes)):
                    rows = slice(q_part.start + block.start, q_part.start + block.stop)
                    best, shift = self._best_shift([q[:, block] for q in q_spectra], d_spectra)
                    scores[rows, db_rows] = best.numpy()
                    shifts[rows, db_rows] = shift.numpy()
        return scores, shift_to_yaw(shifts, columns)

    def _best_shift(
        self, q_spectra: list[torch.Tensor], d_spectra: tuple[torch.Tensor, ...]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """(Q, D) minimum masked Hamming distance and its shift for one block of query spectra."""
        import torch

        columns = self.columns
        agreement = correlate(q_spectra[1], d_spectra[1], columns)
        valid = correlate(q_spectra[2], d_spectra[2], columns)
        if self.window is not None:
            estimate = phase_correlate(q_spectra[0], d_spectra[0], columns, PHASE_FLOOR).argmax(dim=0)
            offsets = torch.arange(-self.window, self.window + 1)[:, None, None]
            candidates = torch.remainder(estimate[None] + offsets, columns)
            agreement, valid = torch.gather(agreement, 0, candidates), torch.gather(valid, 0, candidates)
        valid = 2.0 * torch.round(valid)
        distance = torch.where(valid > 0, 0.5 * (valid - torch.round(agreement)) / valid.clamp(min=1.0), 1.0)
        best, position = distance.min(dim=0)
        if self.window is None:
            return best, position
        return best, torch.gather(candidates, 0, position[None])[0]

    def pair_distance(self, query: np.ndarray, candidate: np.ndarray) -> tuple[float, float]:
        """Distance and yaw of one pair with NumPy FFTs and boolean bit operations (reference for tests)."""
        (q_image,), (q_template,), (q_mask,) = self._decode(np.asarray(query)[None])
        (c_image,), (c_template,), (c_mask,) = self._decode(np.asarray(candidate)[None])
        if self.window is None:
            trials = range(self.columns)
        else:
            cross = (np.conj(np.fft.fft(q_image, axis=1)) * np.fft.fft(c_image, axis=1)).sum(axis=0)
            magnitude = np.abs(cross)
            unit = np.where(magnitude > PHASE_FLOOR * magnitude.max(), cross / np.maximum(magnitude, 1e-300), 0)
            estimate = int(np.argmax(np.fft.ifft(unit).real))
            trials = [(estimate + o) % self.columns for o in range(-self.window, self.window + 1)]
        best, best_shift = np.inf, 0
        for s in trials:
            invalid = q_mask | np.roll(c_mask, -s, axis=1)
            valid = np.count_nonzero(~invalid)
            differ = np.count_nonzero((q_template ^ np.roll(c_template, -s, axis=1)) & ~invalid)
            distance = differ / valid if valid else 1.0
            if distance < best:
                best, best_shift = distance, s
        return float(best), float(shift_to_yaw(best_shift, self.columns))
