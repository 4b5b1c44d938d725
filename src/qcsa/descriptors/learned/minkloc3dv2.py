"""MinkLoc3Dv2 (Komorowski, ICPR 2022): sparse FPN with ECA blocks and GeM pooling.

Re-implemented on :mod:`qcsa.descriptors.learned.sparse` with MinkowskiEngine
semantics so the released raw state dicts (jac99/MinkLoc3Dv2
``weights/minkloc3dv2_{baseline,refined}.pth``) load strictly: module names give
the keys ``backbone.*`` and ``pooling.pooling.p`` of the release. Data flow of
the released ``MinkFPN`` (``models/minkloc3dv2.txt``):

* conv0 (k = conv0_kernel, stride 1) + BN + ReLU to planes[0];
* per level i: k2 s2 conv (width kept) + BN + ReLU, then layers[i] ECA basic
  blocks to planes[i] (conv3-BN-ReLU-conv3-BN-ECA + shortcut (1x1 conv + BN when
  the width changes), ReLU); ECA = per-scan mean of the features, 1-D conv over
  channels (kernel t or t + 1 to make it odd, t = int(|log2(C) + b| / gamma),
  no bias), sigmoid, channel-wise product;
* top-down: 1x1 conv of the last level to feature_size, then num_top_down times
  (k2 s2 transposed conv + 1x1 conv of the next finer level's output);
* GeM: (mean over voxels of clamp(f, eps)^p)^(1/p) per scan, learnable p,
  not normalised.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from qcsa.descriptors.learned.sparse import (
    MinkowskiBatchNorm,
    SparseConv3d,
    SparseReLU,
    SparseScan,
    SparseTensor,
    global_gem,
    global_mean,
)

ORDER = "minkowski"


@dataclass(frozen=True)
class MinkLoc3Dv2Arch:
    """Architecture numbers of MinkLoc3Dv2.

    ``planes``/``layers``: width and block count per bottom-up level;
    ``num_top_down``: transposed-conv steps; ``conv0_kernel``: first kernel size;
    ``in_channels``; ``feature_size``: lateral width = descriptor size;
    ``eca_gamma``/``eca_b``: ECA kernel-size rule; ``gem_p``: initial GeM
    exponent; ``gem_eps``: GeM clamp.
    """

    planes: tuple[int, ...]
    layers: tuple[int, ...]
    num_top_down: int
    conv0_kernel: int
    in_channels: int
    feature_size: int
    eca_gamma: float
    eca_b: float
    gem_p: float
    gem_eps: float


# models/minkloc3dv2.txt of the release: planes 64,128,64,32, layers 1,1,1,1, num_top_down 2,
# conv0 kernel 5, ECABasicBlock (gamma 2, b 1), feature_size 256, GeM (p = 3, eps 1e-6).
MINKLOC3DV2_RELEASE = MinkLoc3Dv2Arch(
    planes=(64, 128, 64, 32),
    layers=(1, 1, 1, 1),
    num_top_down=2,
    conv0_kernel=5,
    in_channels=1,
    feature_size=256,
    eca_gamma=2.0,
    eca_b=1.0,
    gem_p=3.0,
    gem_eps=1e-6,
)


def minkloc_input(
    points: np.ndarray,
    n_points: int,
    quantization: float,
    seed: int,
    crop_radius_m: float,
    ground_z_m: float,
) -> SparseScan:
    """The released input regime (PointNetVLAD-style submap) made from one raw scan.

    ``points``: (n, 3) or (n, 4) sensor-frame points in metres (a 4th column is
    ignored). Steps: keep points within ``crop_radius_m`` horizontally of the
    sensor and above ``ground_z_m`` (sensor-frame z; ground removal by a
    height plane, as the scans are level); draw ``n_points`` of them without
    replacement with ``np.random.default_rng(seed)`` (all of them if fewer);
    subtract their centroid and divide by the largest absolute coordinate, so
    the cloud spans [-1, 1] (the benchmark's "zero mean, in [-1, 1]");
    coordinates floor(p / quantization), duplicates merged; features ones (m, 1).
    """
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] not in (3, 4):
        raise ValueError(f"minkloc_input: expected an (n, 3) or (n, 4) array of points, got {points.shape}")
    if n_points < 1 or not quantization > 0 or not crop_radius_m > 0:
        raise ValueError(
            f"minkloc_input: need n_points >= 1, quantization > 0, crop_radius_m > 0; "
            f"got {n_points}, {quantization}, {crop_radius_m}"
        )
    xyz = points[:, :3].astype(np.float64)
    if not np.isfinite(xyz).all():
        raise ValueError("minkloc_input: the scan contains NaN or infinite coordinates")
    kept = xyz[(np.hypot(xyz[:, 0], xyz[:, 1]) <= crop_radius_m) & (xyz[:, 2] > ground_z_m)]
    if len(kept) < 2:
        raise ValueError(
            f"minkloc_input: {len(kept)} points left within {crop_radius_m} m and above z = {ground_z_m} m"
        )
    rng = np.random.default_rng(seed)
    sample = kept[rng.choice(len(kept), size=min(n_points, len(kept)), replace=False)]
    centred = sample - sample.mean(axis=0)
    scale = np.abs(centred).max()
    if scale == 0:
        raise ValueError("minkloc_input: all sampled points coincide")
    coords = np.unique(np.floor(centred / scale / quantization).astype(np.int64), axis=0)
    return SparseScan(torch.from_numpy(coords), torch.ones(len(coords), 1))


def _conv(cin: int, cout: int, kernel: int, stride: int = 1, transposed: bool = False) -> SparseConv3d:
    return SparseConv3d(cin, cout, kernel, stride, ORDER, transposed)


class ECALayer(nn.Module):
    """Efficient channel attention: features times sigmoid(conv1d over channels of the per-scan mean)."""

    def __init__(self, channels: int, gamma: float, b: float):
        super().__init__()
        t = int(abs((np.log2(channels) + b) / gamma))
        k = t if t % 2 else t + 1
        self.conv = nn.Conv1d(1, 1, kernel_size=k, padding=(k - 1) // 2, bias=False)

    def forward(self, x: SparseTensor) -> SparseTensor:
        gate = torch.sigmoid(self.conv(global_mean(x)[:, None, :])[:, 0, :])  # (B, C)
        return x.replace(x.feats * gate[x.batch])


class ECABasicBlock(nn.Module):
    """relu(ECA(BN(conv3(relu(BN(conv3 x))))) + shortcut x), shortcut = identity or 1x1 conv + BN."""

    def __init__(self, cin: int, cout: int, arch: MinkLoc3Dv2Arch):
        super().__init__()
        self.conv1 = _conv(cin, cout, 3)
        self.norm1 = MinkowskiBatchNorm(cout)
        self.conv2 = _conv(cout, cout, 3)
        self.norm2 = MinkowskiBatchNorm(cout)
        self.relu = SparseReLU()
        self.eca = ECALayer(cout, arch.eca_gamma, arch.eca_b)
        self.downsample = nn.Sequential(_conv(cin, cout, 1), MinkowskiBatchNorm(cout)) if cin != cout else None

    def forward(self, x: SparseTensor) -> SparseTensor:
        out = self.eca(self.norm2(self.conv2(self.relu(self.norm1(self.conv1(x))))))
        residual = x if self.downsample is None else self.downsample(x)
        return x.replace(torch.relu(out.feats + residual.feats))


class MinkFPN(nn.Module):
    """The released MinkFPN backbone: stride-1 batch -> feature_size features at stride 2^(levels - top-down)."""

    def __init__(self, arch: MinkLoc3Dv2Arch):
        super().__init__()
        if len(arch.planes) != len(arch.layers) or not 0 < arch.num_top_down < len(arch.planes):
            raise ValueError(f"MinkFPN: inconsistent planes {arch.planes}, layers {arch.layers}, "
                             f"num_top_down {arch.num_top_down}")
        self.arch = arch
        width = arch.planes[0]
        self.conv0 = _conv(arch.in_channels, width, arch.conv0_kernel)
        self.bn0 = MinkowskiBatchNorm(width)
        self.convs, self.bn, self.blocks = nn.ModuleList(), nn.ModuleList(), nn.ModuleList()
        for plane, count in zip(arch.planes, arch.layers):
            self.convs.append(_conv(width, width, 2, 2))
            self.bn.append(MinkowskiBatchNorm(width))
            blocks = []
            for _ in range(count):
                blocks.append(ECABasicBlock(width, plane, arch))
                width = plane
            self.blocks.append(nn.Sequential(*blocks))
        self.conv1x1, self.tconvs = nn.ModuleList(), nn.ModuleList()
        for i in range(arch.num_top_down):
            self.conv1x1.append(_conv(arch.planes[-1 - i], arch.feature_size, 1))
            self.tconvs.append(_conv(arch.feature_size, arch.feature_size, 2, 2, transposed=True))
        self.conv1x1.append(_conv(arch.planes[-1 - arch.num_top_down], arch.feature_size, 1))
        self.relu = SparseReLU()
        for m in self.modules():  # the release's ResNetBase initialisation (transposed convs keep theirs)
            if isinstance(m, SparseConv3d) and not m.transposed:
                fan_out = m.out_channels * m.kernel_size**3
                nn.init.normal_(m.kernel, std=np.sqrt(2.0 / fan_out))
            elif isinstance(m, MinkowskiBatchNorm):
                nn.init.constant_(m.bn.weight, 1)
                nn.init.constant_(m.bn.bias, 0)

    def forward(self, x: SparseTensor) -> SparseTensor:
        if x.stride != 1 or x.feats.shape[1] != self.arch.in_channels:
            raise ValueError(
                f"MinkFPN: expected a stride-1 batch with {self.arch.in_channels} features, "
                f"got stride {x.stride} with {x.feats.shape[1]}"
            )
        levels = len(self.convs)
        x = self.relu(self.bn0(self.conv0(x)))
        lateral = []
        for i, (conv, bn, block) in enumerate(zip(self.convs, self.bn, self.blocks)):
            x = block(self.relu(bn(conv(x))))
            if levels - 1 - self.arch.num_top_down <= i < levels - 1:
                lateral.append(x)
        x = self.conv1x1[0](x)
        for i, tconv in enumerate(self.tconvs):
            up = tconv(x)
            x = up.replace(up.feats + self.conv1x1[i + 1](lateral[-1 - i]).feats)
        return x


class GeM(nn.Module):
    """Generalised-mean pooling with learnable exponent ``p`` (key ``p``)."""

    def __init__(self, p: float, eps: float):
        super().__init__()
        self.p = nn.Parameter(torch.ones(1) * p)
        self.eps = eps

    def forward(self, x: SparseTensor) -> torch.Tensor:
        return global_gem(x, self.p, self.eps)


class PoolingWrapper(nn.Module):
    """Holds the pooling as ``.pooling`` (the release's key prefix ``pooling.pooling``)."""

    def __init__(self, pooling: nn.Module):
        super().__init__()
        self.pooling = pooling

    def forward(self, x: SparseTensor) -> torch.Tensor:
        return self.pooling(x)


class MinkLoc3Dv2(nn.Module):
    """MinkLoc3Dv2: a stride-1 batch of :func:`minkloc_input` scans -> (B, feature_size) GeM descriptors."""

    def __init__(self, arch: MinkLoc3Dv2Arch = MINKLOC3DV2_RELEASE):
        super().__init__()
        self.backbone = MinkFPN(arch)
        self.pooling = PoolingWrapper(GeM(arch.gem_p, arch.gem_eps))

    def forward(self, x: SparseTensor) -> torch.Tensor:
        return self.pooling(self.backbone(x))
