"""OverlapTransformer (Ma et al., RA-L 2022): range image -> width-1 convolutions -> transformer -> NetVLAD.

Input (the official ``range_projection`` followed by the PNG round trip of the
released training data): a spherical projection of the scan onto
``height`` x ``width`` pixels, column u = floor(0.5 (1 - atan2(y, x) / pi) W)
(clamped), row v = floor((1 - (asin(z / r) - fov_down) / (fov_up - fov_down)) H)
(clamped, row 0 at the top), only points with 0 < r < ``max_range_m``; the
nearest point of a pixel wins; the pixel holds its range rounded to an integer
number of ``range_unit_m`` (uint8, saturating at 255; released: whole metres),
empty pixels 0. The network sees these values as floats, unnormalised.

Network (module names and shapes match the released ``state_dict``): 11 convs
with width-1 kernels and no padding, each followed by ReLU, collapse the rows
to one; a 1x1 conv to 256 channels + ReLU; a one-layer transformer encoder
(d_model 256, 4 heads, feed-forward 1024, dropout 0, post-norm, the columns as
the sequence, no positional encoding); the conv feature and the transformer
output concatenated (512) -> 1x1 conv to 1024 + ReLU -> L2 over channels;
NetVLAD (64 clusters, gating, no batch norm) to 256; L2. The batch norms,
``linear``, ``linear1..3`` and ``bnl1..3`` of the release are defined but
unused (they exist so that the released file loads strictly). A circular
column shift of the image permutes the columns only, so the descriptor is
exactly invariant to it (up to float summation order).
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

#: (kernel height, stride along the rows, output channels) of conv1..conv11; all kernels are 1 wide.
CONV_STACK = ((5, 1, 16), (3, 2, 32), (3, 2, 64), (3, 2, 64), (2, 2, 128)) + ((1, 2, 128),) * 6
#: Image width of the release; the unused ``linear`` is sized for it whatever the input width.
RELEASED_WIDTH = 900


def range_image(
    points: np.ndarray,
    *,
    height: int,
    width: int,
    fov_up_deg: float,
    fov_down_deg: float,
    max_range_m: float,
    range_unit_m: float,
) -> np.ndarray:
    """uint8 (height, width) range image of an (n, >=3) sensor-frame scan in metres (see module docstring)."""
    if not fov_down_deg < fov_up_deg:
        raise ValueError(f"fov_down_deg ({fov_down_deg}) must be below fov_up_deg ({fov_up_deg})")
    xyz = np.asarray(points, dtype=np.float64)[:, :3]
    depth = np.linalg.norm(xyz, axis=1)
    keep = (depth > 0) & (depth < max_range_m)
    xyz, depth = xyz[keep], depth[keep]
    up, down = np.deg2rad(fov_up_deg), np.deg2rad(fov_down_deg)
    u = np.floor(0.5 * (1.0 - np.arctan2(xyz[:, 1], xyz[:, 0]) / np.pi) * width)
    v = np.floor((1.0 - (np.arcsin(xyz[:, 2] / depth) - down) / (up - down)) * height)
    pixel = np.clip(v, 0, height - 1).astype(np.int64) * width + np.clip(u, 0, width - 1).astype(np.int64)
    order = np.argsort(depth, kind="stable")
    pixel, depth = pixel[order], depth[order]
    first = np.unique(pixel, return_index=True)[1]  # nearest point of each pixel
    image = np.zeros(height * width, dtype=np.uint8)
    image[pixel[first]] = np.clip(np.rint(depth[first] / range_unit_m), 0, 255).astype(np.uint8)
    return image.reshape(height, width)


def collapsed_height(height: int) -> int:
    """Rows left after conv1..conv11 for an input of ``height`` rows (0 if the stack does not fit)."""
    for kernel, stride, _ in CONV_STACK:
        if height < kernel:
            return 0
        height = (height - kernel) // stride + 1
    return height


class ContextGating(nn.Module):
    """x * sigmoid(x W + b) over a (B, dim) batch."""

    def __init__(self, dim: int):
        super().__init__()
        self.gating_weights = nn.Parameter(torch.randn(dim, dim) / dim**0.5)
        self.gating_biases = nn.Parameter(torch.randn(dim) / dim**0.5)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * torch.sigmoid(x @ self.gating_weights + self.gating_biases)


class NetVlad(nn.Module):
    """NetVLAD over (B, N, F) local features with soft assignment, intra- and L2 normalisation, a linear
    projection to ``output_dim`` and context gating (no batch norm; ``bn2`` exists for loading only)."""

    def __init__(self, feature_size: int, clusters: int, output_dim: int):
        super().__init__()
        scale = 1.0 / feature_size**0.5
        self.cluster_weights = nn.Parameter(torch.randn(feature_size, clusters) * scale)
        self.cluster_weights2 = nn.Parameter(torch.randn(1, feature_size, clusters) * scale)
        self.hidden1_weights = nn.Parameter(torch.randn(clusters * feature_size, output_dim) * scale)
        self.cluster_biases = nn.Parameter(torch.randn(clusters) * scale)
        self.bn2 = nn.BatchNorm1d(output_dim)
        self.context_gating = ContextGating(output_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        assignment = torch.softmax(x @ self.cluster_weights + self.cluster_biases, dim=-1)  # (B, N, K)
        residuals = x.transpose(1, 2) @ assignment - assignment.sum(1, keepdim=True) * self.cluster_weights2
        vlad = F.normalize(residuals, dim=1).flatten(1)  # (B, F * K), feature-major
        return self.context_gating(F.normalize(vlad, dim=1) @ self.hidden1_weights)


class OverlapTransformerNet(nn.Module):
    """(B, 1, height, W) range images (any width W) -> (B, 256) L2-normalised descriptors."""

    #: Modules of the released state dict that :meth:`forward` never reads (shipped as zeros, checkpoints.py).
    UNUSED_MODULES = ("linear", "linear1", "linear2", "linear3", "bnl1", "bnl2", "bnl3")

    def __init__(self, height: int):
        super().__init__()
        if collapsed_height(height) != 1:
            raise ValueError(
                f"OverlapTransformer: the conv stack must reduce {height} rows to exactly one "
                f"(got {collapsed_height(height)}); 64 (released) and 32 rows do"
            )
        channels = 1
        for i, (kernel, stride, out) in enumerate(CONV_STACK, start=1):
            setattr(self, f"conv{i}", nn.Conv2d(channels, out, (kernel, 1), (stride, 1), bias=False))
            setattr(self, f"bn{i}", nn.BatchNorm2d(out))
            channels = out
        layer = nn.TransformerEncoderLayer(256, 4, 1024, dropout=0.0, activation="relu", batch_first=False)
        self.transformer_encoder = nn.TransformerEncoder(layer, num_layers=1, enable_nested_tensor=False)
        self.convLast1 = nn.Conv2d(128, 256, 1, bias=False)
        self.bnLast1 = nn.BatchNorm2d(256)
        self.convLast2 = nn.Conv2d(512, 1024, 1, bias=False)
        self.bnLast2 = nn.BatchNorm2d(1024)
        self.linear = nn.Linear(128 * RELEASED_WIDTH, 256)
        self.net_vlad = NetVlad(1024, 64, 256)
        for i in (1, 2, 3):
            setattr(self, f"linear{i}", nn.Linear(256, 256))
            setattr(self, f"bnl{i}", nn.BatchNorm2d(256))

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        x = images
        for i in range(1, len(CONV_STACK) + 1):
            x = F.relu(getattr(self, f"conv{i}")(x))
        local = F.relu(self.convLast1(x))  # (B, 256, 1, W)
        tokens = local.squeeze(2).permute(2, 0, 1)  # (W, B, 256): columns are the sequence
        context = self.transformer_encoder(tokens).permute(1, 2, 0).unsqueeze(2)
        x = F.relu(self.convLast2(torch.cat((local, context), dim=1)))
        x = F.normalize(x, dim=1).squeeze(2).transpose(1, 2)  # (B, W, 1024)
        return F.normalize(self.net_vlad(x), dim=1)
