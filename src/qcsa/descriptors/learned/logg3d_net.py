"""LoGG3D-Net (Vidanapathirana et al., ICRA 2022): SPVCNN point-voxel backbone and second-order pooling.

Re-implemented on :mod:`qcsa.descriptors.learned.sparse` with torchsparse 1.4
semantics so the released checkpoints (csiro-robotics/LoGG3D-Net,
``model_state_dict``) load strictly: module names give the keys ``spvcnn.*`` and
``sop.*`` of the release. Data flow of the released ``SPVCNN(cr=0.64,
pres=vres=0.05)``:

* points = the input voxels (coordinates at stride 1, features x, y, z, intensity);
  stem: two 3^3 conv + BN + ReLU;
* stage1..4: k2 s2 conv + BN + ReLU, then two residual blocks
  (conv3-BN-ReLU-conv3-BN + shortcut (identity, or 1x1 conv + BN when the width
  changes), ReLU), tensor strides 2, 4, 8, 16;
* point branch: voxel -> point = trilinear interpolation from the 8 voxels at
  floor(c / s) s + {0, s}^3 (weights of missing voxels zeroed, renormalised
  by their sum + 1e-8); point -> voxel = mean over the points of each voxel at
  stride s; point_transforms (Linear + BN1d + ReLU) added after stage4, up2, up4;
  dropout on the voxel features entering up1 and up3 (training only);
* up1..up4: k2 s2 transposed conv + BN + ReLU onto the finer cached
  coordinates, concatenation with the skip (x3, x2, x1, x0) after it, two
  residual blocks; classifier Linear -> per-point features;
* SOP: per scan the element-wise maximum over points of f f^T, matrix power
  normalisation U diag(sqrt(s)) V^T from the SVD in float64, flattened, L2
  normalised -> float64 (B, feature_dim^2). ``sop.fc1/fc2`` exist in the release
  but are unused (kept for strict loading).

Deviation: the release pads the scans of a batch with zero points before the
maximum (``pad_sequence``), so a batched scan's descriptor can depend on its
batch mates; here each scan's maximum runs over its own points only, which is
the release's batch-of-one evaluation for every scan.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from qcsa.descriptors.learned.sparse import (
    SparseBatchNorm,
    SparseConv3d,
    SparseReLU,
    SparseScan,
    SparseTensor,
    cat_features,
    coordinate_keys,
    global_max,
    kernel_offsets,
    key_shift,
)

ORDER = "torchsparse"


@dataclass(frozen=True)
class LoGG3DArch:
    """Architecture numbers of LoGG3D-Net.

    ``channels``: the nine SPVCNN widths cs (stem, stage1..4, up1..4);
    ``in_channels``: input features per voxel; ``feature_dim``: per-point output
    (SOP gives feature_dim^2); ``sop_hidden``: widths of the unused sop.fc1/fc2;
    ``dropout``: dropout probability of the point branch; ``interp_eps``: added to
    the trilinear weight sum.
    """

    channels: tuple[int, ...]
    in_channels: int
    feature_dim: int
    sop_hidden: tuple[int, int]
    dropout: float
    interp_eps: float


# The release: cs = int(0.64 * (32, 32, 64, 128, 256, 256, 128, 96, 96)), 4 input features,
# 16-D point features, sop.fc1 256 -> 128 and fc2 128 -> 64 (4096/2048/1024 scaled by 256/4096).
LOGG3D_RELEASE = LoGG3DArch(
    channels=(20, 20, 40, 81, 163, 163, 81, 61, 61),
    in_channels=4,
    feature_dim=16,
    sop_hidden=(128, 64),
    dropout=0.3,
    interp_eps=1e-8,
)


def logg3d_input(points: np.ndarray, voxel_m: float) -> SparseScan:
    """The released input of one scan: (n, 3) or (n, 4) sensor-frame points in metres (+ intensity).

    Voxel coordinates round(xyz / voxel_m) - their minimum; the first point of
    each voxel (in input order) is kept, its raw x, y, z (metres) and intensity
    (0 when absent) are the 4 features. Voxels are sorted by coordinates.
    """
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] not in (3, 4) or len(points) == 0:
        raise ValueError(f"logg3d_input: expected a non-empty (n, 3) or (n, 4) array of points, got {points.shape}")
    if not voxel_m > 0:
        raise ValueError(f"logg3d_input: voxel_m must be > 0, got {voxel_m}")
    xyz = points[:, :3].astype(np.float64)
    if not np.isfinite(xyz).all():
        raise ValueError("logg3d_input: the scan contains NaN or infinite coordinates")
    coords = np.round(xyz / voxel_m).astype(np.int64)
    coords -= coords.min(axis=0)
    span = coords.max(axis=0) + 1
    ravel = (coords[:, 0] * span[1] + coords[:, 1]) * span[2] + coords[:, 2]
    _, first = np.unique(ravel, return_index=True)
    intensity = points[:, 3] if points.shape[1] == 4 else np.zeros(len(points))
    feats = np.column_stack([xyz, intensity])[first].astype(np.float32)
    return SparseScan(torch.from_numpy(coords[first]), torch.from_numpy(feats))


def _conv_bn_relu(cin: int, cout: int, kernel: int, stride: int = 1, transposed: bool = False) -> nn.Sequential:
    return nn.Sequential(
        SparseConv3d(cin, cout, kernel, stride, ORDER, transposed), SparseBatchNorm(cout), SparseReLU()
    )


class ConvBlock(nn.Module):
    """``net`` = sparse conv + BN + ReLU (torchsparse Basic(De)ConvolutionBlock)."""

    def __init__(self, cin: int, cout: int, kernel: int, stride: int = 1, transposed: bool = False):
        super().__init__()
        self.net = _conv_bn_relu(cin, cout, kernel, stride, transposed)

    def forward(self, x: SparseTensor) -> SparseTensor:
        return self.net(x)


class ResidualBlock(nn.Module):
    """relu(conv3-BN-ReLU-conv3-BN (x) + shortcut (x)), shortcut = identity or 1x1 conv + BN."""

    def __init__(self, cin: int, cout: int):
        super().__init__()
        self.net = nn.Sequential(
            SparseConv3d(cin, cout, 3, 1, ORDER), SparseBatchNorm(cout), SparseReLU(),
            SparseConv3d(cout, cout, 3, 1, ORDER), SparseBatchNorm(cout),
        )
        self.downsample = nn.Sequential() if cin == cout else nn.Sequential(
            SparseConv3d(cin, cout, 1, 1, ORDER), SparseBatchNorm(cout)
        )

    def forward(self, x: SparseTensor) -> SparseTensor:
        return x.replace(torch.relu(self.net(x).feats + self.downsample(x).feats))


def _stage(cin: int, cmid: int, cout: int) -> nn.Sequential:
    return nn.Sequential(ConvBlock(cin, cmid, 2, 2), ResidualBlock(cmid, cout), ResidualBlock(cout, cout))


def _up(cin: int, cout: int, cskip: int) -> nn.ModuleList:
    return nn.ModuleList([
        ConvBlock(cin, cout, 2, 2, transposed=True),
        nn.Sequential(ResidualBlock(cout + cskip, cout), ResidualBlock(cout, cout)),
    ])


def _point_transform(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(cin, cout), nn.BatchNorm1d(cout), nn.ReLU())


class PointVoxelMaps:
    """Point <-> voxel maps of the input voxels (the points) at each tensor stride, built once per batch."""

    def __init__(self, points: SparseTensor, eps: float):
        self.points, self.eps = points, eps
        self._voxel_rows: dict[int, torch.Tensor] = {}
        self._trilinear: dict[int, torch.Tensor] = {}  # stride -> sparse (n_points, n_voxels) weights

    def _base(self, stride: int) -> torch.Tensor:
        base = self.points.coords.clone()
        base[:, 1:] = torch.div(base[:, 1:], stride, rounding_mode="floor") * stride
        return base

    def to_voxels(self, feats: torch.Tensor, voxels: SparseTensor) -> SparseTensor:
        """Voxel features at ``voxels``' stride: mean of the point features in each voxel."""
        s = voxels.stride
        if s not in self._voxel_rows:
            self._voxel_rows[s] = voxels.cache.lookup(s, coordinate_keys(self._base(s)))
        rows = self._voxel_rows[s]
        sums = feats.new_zeros(len(voxels.coords), feats.shape[1]).index_add(0, rows, feats)
        counts = torch.bincount(rows, minlength=len(voxels.coords)).clamp(min=1)
        return voxels.replace(sums / counts[:, None].to(feats.dtype))

    def to_points(self, voxels: SparseTensor) -> torch.Tensor:
        """(n_points, C) trilinear interpolation of the voxel features at each point."""
        s = voxels.stride
        if s not in self._trilinear:
            base = self._base(s)
            corners = kernel_offsets(2, ORDER).to(base.device)  # (8, 3)
            keys = coordinate_keys(base)[:, None] + key_shift(corners * s)[None, :]
            rows = voxels.cache.lookup(s, keys)  # (n, 8)
            frac = (self.points.coords[:, 1:] - base[:, 1:]).to(voxels.feats.dtype) / s  # (n, 3) in [0, 1)
            w = torch.where(corners[None, :, :].bool(), frac[:, None, :], 1 - frac[:, None, :]).prod(dim=2)
            w = torch.where(rows >= 0, w, 0)
            w = w / (w.sum(dim=1, keepdim=True) + self.eps)
            hit = rows >= 0
            point = torch.arange(len(rows), device=rows.device)[:, None].expand_as(rows)
            matrix = torch.sparse_coo_tensor(
                torch.stack([point[hit], rows[hit]]), w[hit], (len(rows), len(voxels.coords)),
                check_invariants=False,
            ).coalesce()
            with warnings.catch_warnings():  # "sparse CSR support is in beta"
                warnings.simplefilter("ignore", UserWarning)
                self._trilinear[s] = matrix.to_sparse_csr()
        return self._trilinear[s] @ voxels.feats


class SPVCNN(nn.Module):
    """The released SPVCNN backbone: (n, in_channels) voxel features -> (n, feature_dim) point features."""

    def __init__(self, arch: LoGG3DArch):
        super().__init__()
        cs = arch.channels
        self.arch = arch
        self.stem = nn.Sequential(
            SparseConv3d(arch.in_channels, cs[0], 3, 1, ORDER), SparseBatchNorm(cs[0]), SparseReLU(),
            SparseConv3d(cs[0], cs[0], 3, 1, ORDER), SparseBatchNorm(cs[0]), SparseReLU(),
        )
        self.stage1 = _stage(cs[0], cs[0], cs[1])
        self.stage2 = _stage(cs[1], cs[1], cs[2])
        self.stage3 = _stage(cs[2], cs[2], cs[3])
        self.stage4 = _stage(cs[3], cs[3], cs[4])
        self.up1 = _up(cs[4], cs[5], cs[3])
        self.up2 = _up(cs[5], cs[6], cs[2])
        self.up3 = _up(cs[6], cs[7], cs[1])
        self.up4 = _up(cs[7], cs[8], cs[0])
        self.classifier = nn.Sequential(nn.Linear(cs[8], arch.feature_dim))
        self.point_transforms = nn.ModuleList([
            _point_transform(cs[0], cs[4]), _point_transform(cs[4], cs[6]), _point_transform(cs[6], cs[8])
        ])
        self.dropout = nn.Dropout(arch.dropout)
        for m in self.modules():
            if isinstance(m, nn.BatchNorm1d):
                nn.init.constant_(m.weight, 1)
                nn.init.constant_(m.bias, 0)

    def forward(self, x: SparseTensor) -> torch.Tensor:
        if x.stride != 1 or x.feats.shape[1] != self.arch.in_channels:
            raise ValueError(
                f"SPVCNN: expected a stride-1 batch with {self.arch.in_channels} features, "
                f"got stride {x.stride} with {x.feats.shape[1]}"
            )
        maps = PointVoxelMaps(x, self.arch.interp_eps)
        x0 = self.stem(x)
        z0 = maps.to_points(x0)
        x1 = self.stage1(maps.to_voxels(z0, x0))
        x2 = self.stage2(x1)
        x3 = self.stage3(x2)
        x4 = self.stage4(x3)
        z1 = maps.to_points(x4) + self.point_transforms[0](z0)

        y1 = maps.to_voxels(z1, x4)
        y1 = self.up1[1](cat_features([self.up1[0](y1.replace(self.dropout(y1.feats))), x3]))
        y2 = self.up2[1](cat_features([self.up2[0](y1), x2]))
        z2 = maps.to_points(y2) + self.point_transforms[1](z1)

        y3 = maps.to_voxels(z2, y2)
        y3 = self.up3[1](cat_features([self.up3[0](y3.replace(self.dropout(y3.feats))), x1]))
        y4 = self.up4[1](cat_features([self.up4[0](y3), x0]))
        z3 = maps.to_points(y4) + self.point_transforms[2](z2)
        return self.classifier(z3)


class SOP(nn.Module):
    """Second-order pooling: per-scan max of f f^T, SVD square root (float64), flattened, L2-normalised."""

    def __init__(self, feature_dim: int, hidden: tuple[int, int]):
        super().__init__()
        self.feature_dim = feature_dim
        self.fc1 = nn.Linear(feature_dim * feature_dim, hidden[0])  # unused, as released
        self.fc2 = nn.Linear(hidden[0], hidden[1])  # unused, as released

    def forward(self, feats: torch.Tensor, batch: torch.Tensor, batch_size: int) -> torch.Tensor:
        d = self.feature_dim
        outer = (feats[:, :, None] * feats[:, None, :]).reshape(len(feats), d * d)
        pooled = global_max(outer, batch, batch_size).reshape(batch_size, d, d).double()
        u, s, vh = torch.linalg.svd(pooled)
        root = u @ torch.diag_embed(s.sqrt()) @ vh
        return nn.functional.normalize(root.reshape(batch_size, d * d), dim=1)


class LoGG3DNet(nn.Module):
    """LoGG3D-Net: a stride-1 batch of :func:`logg3d_input` scans -> float64 (B, 256) L2-normalised descriptors."""

    def __init__(self, arch: LoGG3DArch = LOGG3D_RELEASE):
        super().__init__()
        self.spvcnn = SPVCNN(arch)
        self.sop = SOP(arch.feature_dim, arch.sop_hidden)

    def forward(self, x: SparseTensor) -> torch.Tensor:
        return self.sop(self.spvcnn(x), x.batch, x.batch_size)
