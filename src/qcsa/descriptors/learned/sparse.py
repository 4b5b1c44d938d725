"""Sparse 3-D convolution in plain PyTorch with the semantics of torchsparse 1.4 and MinkowskiEngine.

A batch of voxelised scans is a :class:`SparseTensor`: int64 coordinates
``[b, x, y, z]`` (scan index first; x, y, z in finest-voxel units, multiples of
the tensor stride) and float features, one row per occupied voxel. Every
tensor derived from one batch shares a :class:`CoordinateCache` holding the
coordinate map of each tensor stride and the kernel maps, so a transposed
convolution finds the finer coordinates again and a kernel map is built once.

Semantics (both libraries; docs/reference_implementations.md):

* stride-1 convolution, odd kernel k: submanifold, output coordinates = input
  coordinates, ``out[c] = sum_d x[c + d t] @ W[index(d)]`` over the offsets
  d in {-k//2 .. k//2}^3 present (cross-correlation, t = tensor stride);
* 1x1 convolution: ``x @ W`` with W of shape (C_in, C_out);
* k2 s2 convolution: output coordinates ``unique(floor(c / 2t) 2t)``, each input
  voxel feeds exactly its parent p with offset d = (c - p) / t in {0, 1}^3;
* k2 s2 transposed convolution: onto the cached coordinates of stride t,
  ``out[q] = x[parent(q)] @ W[index(d)]``;
* kernels laid out (k^3, C_in, C_out), or (C_in, C_out) for k = 1, no bias.

The weight index of an offset is the only difference between the libraries
(:func:`kernel_offsets`): MinkowskiEngine runs x fastest for every k
(index = ix + k iy + k^2 iz); torchsparse 1.4 does so for odd k but runs z
fastest (x slowest) for even k. The dense equivalent of ``W[index(d)]`` is
``conv3d`` weight ``[:, :, d_x + k//2, d_y + k//2, d_z + k//2]`` transposed to
(C_in, C_out) on a tensor laid out [x, y, z] (``conv_transpose3d`` weight
``[:, :, d_x, d_y, d_z]`` as is).

Kernel maps come from sorting 64-bit coordinate keys once and looking
neighbours up with ``searchsorted``; convolutions gather, multiply per offset
and scatter with one ``index_add_``, all differentiable.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

OFFSET_ORDERS = ("torchsparse", "minkowski")
# Coordinate key: ((b R + x + o) R + y + o) R + z + o with R = 2^FIELD_BITS, o = R / 2.
FIELD_BITS = 18
COORD_LIMIT = 2**16  # |x|, |y|, |z| must stay below this (voxels), leaving room for kernel offsets
MAX_SCANS = 2 ** (63 - 3 * FIELD_BITS)  # batch indices must stay below this


def coordinate_keys(coords: torch.Tensor) -> torch.Tensor:
    """int64 keys of (n, 4) [b, x, y, z] coordinates, ordered like the coordinates lexicographically."""
    r, o = 1 << FIELD_BITS, 1 << (FIELD_BITS - 1)
    return ((coords[:, 0] * r + coords[:, 1] + o) * r + coords[:, 2] + o) * r + coords[:, 3] + o


def coordinates_of_keys(keys: torch.Tensor) -> torch.Tensor:
    """(n, 4) [b, x, y, z] coordinates of keys made by :func:`coordinate_keys`."""
    r, o = 1 << FIELD_BITS, 1 << (FIELD_BITS - 1)
    z, rest = keys % r - o, keys // r
    y, rest = rest % r - o, rest // r
    x, b = rest % r - o, rest // r
    return torch.stack([b, x, y, z], dim=1)


def key_shift(offsets: torch.Tensor) -> torch.Tensor:
    """Key change of moving a coordinate by each (k, 3) offset (the key is linear in the coordinates)."""
    r = 1 << FIELD_BITS
    return (offsets[:, 0] * r + offsets[:, 1]) * r + offsets[:, 2]


def kernel_offsets(kernel_size: int, offset_order: str) -> torch.Tensor:
    """(k^3, 3) int64 unit offsets (dx, dy, dz) in weight-index order of ``offset_order``.

    Odd k: offsets -k//2 .. k//2, even k: 0 .. k-1 (multiply by the tensor stride).
    """
    if offset_order not in OFFSET_ORDERS:
        raise ValueError(f"offset_order must be one of {OFFSET_ORDERS}, got {offset_order!r}")
    r = torch.arange(kernel_size) - (kernel_size // 2 if kernel_size % 2 else 0)
    if offset_order == "torchsparse" and kernel_size % 2 == 0:
        gx, gy, gz = torch.meshgrid(r, r, r, indexing="ij")  # z fastest
    else:
        gz, gy, gx = torch.meshgrid(r, r, r, indexing="ij")  # x fastest
    return torch.stack([gx.reshape(-1), gy.reshape(-1), gz.reshape(-1)], dim=1)


@dataclass
class SparseScan:
    """One voxelised scan: ``coords`` int64 (n, 3) voxel coordinates, ``feats`` float32 (n, C)."""

    coords: torch.Tensor
    feats: torch.Tensor

    def __post_init__(self) -> None:
        self.coords = torch.as_tensor(self.coords).to(torch.int64)
        self.feats = torch.as_tensor(self.feats).to(torch.float32)
        if self.coords.ndim != 2 or self.coords.shape[1] != 3:
            raise ValueError(f"SparseScan.coords must be (n, 3), got {tuple(self.coords.shape)}")
        if self.feats.ndim != 2 or len(self.feats) != len(self.coords):
            raise ValueError(
                f"SparseScan.feats must be (n, C) with n = {len(self.coords)} rows, got {tuple(self.feats.shape)}"
            )


@dataclass
class CoordinateCache:
    """Coordinate maps per tensor stride and kernel maps, shared by all tensors of one batch."""

    coords: dict[int, torch.Tensor] = field(default_factory=dict)
    sorted_keys: dict[int, tuple[torch.Tensor, torch.Tensor]] = field(default_factory=dict)
    kernel_maps: dict[tuple, list] = field(default_factory=dict)
    parents: dict[int, tuple[torch.Tensor, torch.Tensor]] = field(default_factory=dict)

    def sorted_map(self, stride: int) -> tuple[torch.Tensor, torch.Tensor]:
        """(sorted keys, row of each sorted key) of the coordinate map at ``stride``."""
        if stride not in self.sorted_keys:
            keys, rows = torch.sort(coordinate_keys(self.coords[stride]))
            if len(keys) > 1 and bool((keys[1:] == keys[:-1]).any()):
                raise ValueError(f"the coordinates at tensor stride {stride} contain duplicate voxels")
            self.sorted_keys[stride] = keys, rows
        return self.sorted_keys[stride]

    def lookup(self, stride: int, keys: torch.Tensor) -> torch.Tensor:
        """Row of each key in the coordinate map at ``stride``, -1 where absent (any shape)."""
        table, rows = self.sorted_map(stride)
        pos = torch.searchsorted(table, keys).clamp_(max=len(table) - 1)
        return torch.where(table[pos] == keys, rows[pos], -1)

    def parent_map(self, stride: int) -> tuple[torch.Tensor, torch.Tensor]:
        """For each voxel at ``stride``: row of its parent at ``2 stride`` and its offset code dx*4+dy*2+dz.

        Creates the coordinate map at ``2 stride`` (sorted [b, x, y, z]) on first use.
        """
        if stride not in self.parents:
            fine = self.coords[stride]
            parent = fine.clone()
            parent[:, 1:] = torch.div(fine[:, 1:], 2 * stride, rounding_mode="floor") * (2 * stride)
            delta = (fine[:, 1:] - parent[:, 1:]) // stride
            if 2 * stride in self.coords:
                row = self.lookup(2 * stride, coordinate_keys(parent))
            else:
                keys, row = torch.unique(coordinate_keys(parent), return_inverse=True)
                self.coords[2 * stride] = coordinates_of_keys(keys)
                self.sorted_keys[2 * stride] = keys, torch.arange(len(keys), device=keys.device)
            self.parents[stride] = row, delta[:, 0] * 4 + delta[:, 1] * 2 + delta[:, 2]
        return self.parents[stride]

    def stride_map(self, stride: int, offset_order: str) -> list:
        """Per weight index of a k2 s2 kernel: (rows at ``stride``, their parents' rows at ``2 stride``)."""
        key = ("stride", stride, offset_order)
        if key not in self.kernel_maps:
            parent, codes = self.parent_map(stride)
            offsets = kernel_offsets(2, offset_order).to(codes.device)
            code_to_index = torch.argsort(offsets[:, 0] * 4 + offsets[:, 1] * 2 + offsets[:, 2])
            index = code_to_index[codes]
            order = torch.argsort(index, stable=True)
            sizes = torch.bincount(index, minlength=8).tolist()
            self.kernel_maps[key] = [(rows, parent[rows]) for rows in torch.split(order, sizes)]
        return self.kernel_maps[key]

    def neighbour_map(self, stride: int, kernel_size: int, offset_order: str) -> list:
        """Per weight index of a stride-1 odd kernel: (input rows, output rows), or None for the centre."""
        key = (stride, kernel_size, offset_order)
        if key not in self.kernel_maps:
            offsets = kernel_offsets(kernel_size, offset_order)
            index = {tuple(d.tolist()): k for k, d in enumerate(offsets)}
            table, rows = self.sorted_map(stride)
            positive = [k for k, d in enumerate(offsets) if tuple(d.tolist()) > (0, 0, 0)]
            # queries in sorted-key order stay sorted (a constant shift), which keeps the search cache-friendly
            queries = table[None, :] + key_shift(offsets[positive] * stride)[:, None]  # (K/2, n)
            pos = torch.searchsorted(table, queries).clamp_(max=len(table) - 1)
            found = table[pos] == queries
            maps: list = [None] * len(offsets)
            for j, k in enumerate(positive):
                out_rows, in_rows = rows[found[j]], rows[pos[j][found[j]]]
                maps[k] = (in_rows, out_rows)
                maps[index[tuple((-offsets[k]).tolist())]] = (out_rows, in_rows)  # the mirrored offset
            self.kernel_maps[key] = maps
        return self.kernel_maps[key]


class SparseTensor:
    """A batch of sparse voxel features: ``coords`` int64 (n, 4) [b, x, y, z], ``feats`` (n, C).

    ``stride`` is the tensor stride (coordinates are multiples of it), ``batch_size``
    the number of scans; ``cache`` is shared with every tensor derived from this one.
    """

    def __init__(self, coords: torch.Tensor, feats: torch.Tensor, stride: int, batch_size: int, cache: CoordinateCache):
        self.coords, self.feats, self.stride, self.batch_size, self.cache = coords, feats, stride, batch_size, cache

    def replace(self, feats: torch.Tensor) -> SparseTensor:
        """The same voxels with other features (n rows)."""
        if len(feats) != len(self.coords):
            raise ValueError(f"replace: {len(feats)} feature rows for {len(self.coords)} voxels")
        return SparseTensor(self.coords, feats, self.stride, self.batch_size, self.cache)

    @property
    def batch(self) -> torch.Tensor:
        """(n,) scan index of each voxel."""
        return self.coords[:, 0]

    def counts(self) -> torch.Tensor:
        """(B,) voxels per scan."""
        return torch.bincount(self.batch, minlength=self.batch_size)


def collate(scans: list[SparseScan]) -> SparseTensor:
    """The scans as one batch at tensor stride 1 (scan index = position in ``scans``)."""
    if not scans:
        raise ValueError("collate: no scans")
    if len(scans) >= MAX_SCANS:
        raise ValueError(f"collate: at most {MAX_SCANS - 1} scans per batch, got {len(scans)}")
    channels = scans[0].feats.shape[1]
    for i, scan in enumerate(scans):
        if len(scan.coords) == 0:
            raise ValueError(f"collate: scan {i} has no voxels")
        if scan.feats.shape[1] != channels:
            raise ValueError(f"collate: scan {i} has {scan.feats.shape[1]} feature channels, scan 0 has {channels}")
        if int(scan.coords.abs().max()) >= COORD_LIMIT:
            raise ValueError(f"collate: scan {i} has voxel coordinates beyond +-{COORD_LIMIT}")
    batch = torch.cat([torch.full((len(s.coords), 1), i, dtype=torch.int64) for i, s in enumerate(scans)])
    coords = torch.cat([batch, torch.cat([s.coords for s in scans])], dim=1)
    cache = CoordinateCache()
    cache.coords[1] = coords
    return SparseTensor(coords, torch.cat([s.feats for s in scans]), 1, len(scans), cache)


class SparseConv3d(nn.Module):
    """Sparse convolution with parameter ``kernel`` (k^3, C_in, C_out), or (C_in, C_out) for k = 1.

    Supported: stride 1 with odd k (submanifold; k = 1 is a matrix product),
    k = 2 stride 2 (downsampling) and, with ``transposed``, k = 2 stride 2 back onto
    the cached finer coordinates. ``offset_order`` ("torchsparse" | "minkowski")
    sets the weight index of each kernel offset. Initialisation: uniform in
    +-1/sqrt(fan), fan = C_in k^3 (C_out k^3 when transposed), both libraries' default.
    """

    def __init__(
        self,
        in_channels: int,
        out_channels: int,
        kernel_size: int,
        stride: int = 1,
        offset_order: str = "torchsparse",
        transposed: bool = False,
    ):
        super().__init__()
        if offset_order not in OFFSET_ORDERS:
            raise ValueError(f"offset_order must be one of {OFFSET_ORDERS}, got {offset_order!r}")
        strided = (kernel_size, stride) == (2, 2)
        if not (strided or (stride == 1 and kernel_size % 2 == 1 and not transposed)):
            raise ValueError(
                f"unsupported sparse convolution: kernel {kernel_size}, stride {stride}, transposed {transposed} "
                "(supported: odd kernel stride 1, kernel 2 stride 2, kernel 2 stride 2 transposed)"
            )
        self.in_channels, self.out_channels = in_channels, out_channels
        self.kernel_size, self.stride = kernel_size, stride
        self.offset_order, self.transposed = offset_order, transposed
        volume = kernel_size**3
        shape = (volume, in_channels, out_channels) if volume > 1 else (in_channels, out_channels)
        self.kernel = nn.Parameter(torch.empty(shape))
        bound = 1.0 / np.sqrt((out_channels if transposed else in_channels) * volume)
        nn.init.uniform_(self.kernel, -bound, bound)

    def extra_repr(self) -> str:
        return (f"{self.in_channels}, {self.out_channels}, kernel_size={self.kernel_size}, stride={self.stride}, "
                f"offset_order={self.offset_order!r}, transposed={self.transposed}")

    def forward(self, x: SparseTensor) -> SparseTensor:
        if x.feats.shape[1] != self.in_channels:
            raise ValueError(f"{self}: input has {x.feats.shape[1]} channels")
        if self.kernel_size == 1:
            return x.replace(x.feats @ self.kernel)
        if x.cache.coords.get(x.stride) is not x.coords:
            raise ValueError(f"{self}: the input is not on the cached coordinate map of tensor stride {x.stride}")
        if self.stride == 1:
            return self._submanifold(x)
        return self._upsample(x) if self.transposed else self._downsample(x)

    def _submanifold(self, x: SparseTensor) -> SparseTensor:
        maps = x.cache.neighbour_map(x.stride, self.kernel_size, self.offset_order)
        pairs = [(k, m[0], m[1]) for k, m in enumerate(maps) if m is not None and len(m[0])]
        return x.replace(_GatherGemmScatter.apply(x.feats, self.kernel, pairs, len(x.feats), len(maps) // 2))

    def _downsample(self, x: SparseTensor) -> SparseTensor:
        maps = x.cache.stride_map(x.stride, self.offset_order)
        pairs = [(k, fine, coarse) for k, (fine, coarse) in enumerate(maps) if len(fine)]
        coarse = x.cache.coords[2 * x.stride]
        out = _GatherGemmScatter.apply(x.feats, self.kernel, pairs, len(coarse), None)
        return SparseTensor(coarse, out, 2 * x.stride, x.batch_size, x.cache)

    def _upsample(self, x: SparseTensor) -> SparseTensor:
        fine_stride = x.stride // 2
        if x.stride % 2 or fine_stride not in x.cache.coords:
            raise ValueError(f"{self}: no cached coordinates at tensor stride {fine_stride}")
        maps = x.cache.stride_map(fine_stride, self.offset_order)
        pairs = [(k, coarse, fine) for k, (fine, coarse) in enumerate(maps) if len(fine)]
        fine = x.cache.coords[fine_stride]
        out = _GatherGemmScatter.apply(x.feats, self.kernel, pairs, len(fine), None)
        return SparseTensor(fine, out, fine_stride, x.batch_size, x.cache)


class _GatherGemmScatter(torch.autograd.Function):
    """out[o] += x[i] @ W[k] over the (k, input rows i, output rows o) pairs, plus x @ W[centre] if given.

    The backward runs the same gather-GEMM-scatter on the transposed map
    (one gradient buffer, no per-offset full-size temporaries).
    """

    @staticmethod
    def forward(ctx, feats, kernel, pairs, n_out, centre):
        if centre is None:
            out = feats.new_zeros(n_out, kernel.shape[-1])
        else:
            out = feats @ kernel[centre]
        for k, rows_in, rows_out in pairs:
            out.index_add_(0, rows_out, feats.index_select(0, rows_in) @ kernel[k])
        ctx.save_for_backward(feats, kernel)
        ctx.pairs, ctx.centre = pairs, centre
        return out

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad):
        feats, kernel = ctx.saved_tensors
        want_feats, want_kernel = ctx.needs_input_grad[:2]
        grad_feats = grad_kernel = None
        if want_feats:
            grad_feats = grad.new_zeros(feats.shape) if ctx.centre is None else grad @ kernel[ctx.centre].T
        if want_kernel:
            grad_kernel = torch.zeros_like(kernel)
            if ctx.centre is not None:
                grad_kernel[ctx.centre] = feats.T @ grad
        for k, rows_in, rows_out in ctx.pairs:
            g = grad.index_select(0, rows_out)
            if want_feats:
                grad_feats.index_add_(0, rows_in, g @ kernel[k].T)
            if want_kernel:
                grad_kernel[k] = feats.index_select(0, rows_in).T @ g
        return grad_feats, grad_kernel, None, None, None


class SparseBatchNorm(nn.BatchNorm1d):
    """BatchNorm1d on the features (torchsparse ``spnn.BatchNorm``: keys weight, bias, running_*)."""

    def forward(self, x: SparseTensor) -> SparseTensor:
        return x.replace(super().forward(x.feats))


class MinkowskiBatchNorm(nn.Module):
    """BatchNorm1d on the features held as ``.bn`` (MinkowskiEngine: keys bn.weight, bn.bias, bn.running_*)."""

    def __init__(self, num_features: int, eps: float = 1e-5, momentum: float = 0.1):
        super().__init__()
        self.bn = nn.BatchNorm1d(num_features, eps=eps, momentum=momentum)

    def forward(self, x: SparseTensor) -> SparseTensor:
        return x.replace(self.bn(x.feats))


class SparseReLU(nn.Module):
    """ReLU on the features."""

    def forward(self, x: SparseTensor) -> SparseTensor:
        return x.replace(torch.relu(x.feats))


def cat_features(tensors: list[SparseTensor]) -> SparseTensor:
    """Features of tensors on the same coordinate map concatenated along channels (first tensor first)."""
    for t in tensors[1:]:
        if t.coords is not tensors[0].coords and not torch.equal(t.coords, tensors[0].coords):
            raise ValueError("cat_features: the tensors are not on the same coordinates")
    return tensors[0].replace(torch.cat([t.feats for t in tensors], dim=1))


def global_mean(x: SparseTensor) -> torch.Tensor:
    """(B, C) mean of the features over each scan's voxels."""
    sums = x.feats.new_zeros(x.batch_size, x.feats.shape[1]).index_add(0, x.batch, x.feats)
    return sums / x.counts().clamp(min=1).to(sums.dtype)[:, None]


def global_max(feats: torch.Tensor, batch: torch.Tensor, batch_size: int) -> torch.Tensor:
    """(B, C) element-wise maximum of (n, C) ``feats`` over the rows of each scan ``batch`` (every scan present)."""
    if len(batch) > 1 and bool((batch[1:] < batch[:-1]).any()):
        order = torch.argsort(batch, stable=True)
        feats, batch = feats[order], batch[order]
    chunks = torch.split(feats, torch.bincount(batch, minlength=batch_size).tolist())
    return torch.stack([chunk.amax(dim=0) for chunk in chunks])


def global_gem(x: SparseTensor, p: torch.Tensor, eps: float) -> torch.Tensor:
    """(B, C) generalised mean (mean over voxels of clamp(f, eps)^p)^(1/p) per scan."""
    return global_mean(x.replace(x.feats.clamp(min=eps).pow(p))).pow(1.0 / p)
