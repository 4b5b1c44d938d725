"""Circular cross-correlation of stacked 2-D features over every column shift, for all pairs.

For query features ``a`` (Q, F, S) and database features ``b`` (D, F, S) the
correlation

    c[s, q, d] = sum_f sum_j a[q, f, j] * b[d, f, (j + s) mod S]

is computed for all S shifts at once: a real FFT along j, one complex matrix
product over f per frequency (PyTorch, complex64) and an inverse FFT. Shift s
compares database column j + s with query column j, i.e. the database scan
rotated by -s columns matches the query: :func:`shift_to_yaw` turns it into the
yaw that rotates the database scan onto the query.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from qcsa.poses import wrap_angle

if TYPE_CHECKING:  # torch is imported where it is used (a config check imports this module)
    import torch

#: Working memory of one block of pairs, bytes. Blocking bounds memory only;
#: results do not depend on it.
BLOCK_BYTES = 256 * 2**20


def spectra(features: np.ndarray) -> torch.Tensor:
    """(N, F, S) real features -> (K, N, F) complex64 spectra along S, K = S // 2 + 1."""
    import torch

    x = torch.from_numpy(np.ascontiguousarray(features, dtype=np.float32))
    return torch.fft.rfft(x, dim=-1).permute(2, 0, 1).contiguous()


def correlate(query_spectra: torch.Tensor, database_spectra: torch.Tensor, shifts: int) -> torch.Tensor:
    """(S, Q, D) float32 correlations from (K, Q, F) query and (K, D, F) database spectra."""
    import torch

    products = torch.matmul(query_spectra.conj(), database_spectra.transpose(1, 2))
    return torch.fft.irfft(products, n=shifts, dim=0)


def chunks(n: int, size: int) -> list[slice]:
    """Consecutive slices of at most ``size`` (>= 1) items covering range(n)."""
    size = max(1, int(size))
    return [slice(start, min(start + size, n)) for start in range(0, n, size)]


def rows_per_block(bytes_per_row: float, budget: float = BLOCK_BYTES) -> int:
    """How many rows of ``bytes_per_row`` fit in the block budget (at least one)."""
    return max(1, int(budget // max(bytes_per_row, 1.0)))


def shift_to_yaw(shift: np.ndarray, columns: int) -> np.ndarray:
    """Yaw (radians, [-pi, pi)) that rotates the database scan onto the query for column shift(s).

    Columns span 360 degrees counter-clockwise; shift s pairs query column j
    with database column j + s, so the database scan must turn by -s columns.
    """
    return wrap_angle(-np.asarray(shift, dtype=np.float64) * (2.0 * np.pi / columns))


def phase_correlate(
    query_spectra: torch.Tensor, database_spectra: torch.Tensor, shifts: int, floor: float
) -> torch.Tensor:
    """(S, Q, D) phase correlation: the cross-power spectrum summed over features, unit magnitude per frequency.

    Frequencies whose cross-power magnitude is at most ``floor`` times the pair's
    largest are zeroed instead of normalised (they carry round-off, not phase).
    """
    import torch

    products = torch.matmul(query_spectra.conj(), database_spectra.transpose(1, 2))
    magnitude = products.abs()
    keep = magnitude > floor * magnitude.amax(dim=0, keepdim=True)
    unit = torch.where(keep, products / magnitude.clamp(min=torch.finfo(magnitude.dtype).tiny), 0)
    return torch.fft.irfft(unit, n=shifts, dim=0)
