"""The pure-PyTorch sparse convolution against dense conv3d / conv_transpose3d and hand-made cases."""

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from qcsa.descriptors.learned.sparse import (
    MinkowskiBatchNorm,
    SparseBatchNorm,
    SparseConv3d,
    SparseScan,
    collate,
    global_gem,
    global_max,
    global_mean,
    kernel_offsets,
)

ORDERS = ("torchsparse", "minkowski")


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def spec_offsets(k: int, order: str) -> list[tuple[int, int, int]]:
    """Offsets in weight-index order as the spec states them (written independently of the module)."""
    r = list(range(-(k // 2), k // 2 + 1)) if k % 2 else list(range(k))
    if order == "torchsparse" and k % 2 == 0:
        return [(x, y, z) for x in r for y in r for z in r]  # x slowest, z fastest
    return [(x, y, z) for z in r for y in r for x in r]  # index = ix + k iy + k^2 iz


def dense_weight(conv: SparseConv3d) -> torch.Tensor:
    """conv3d weight (C_out, C_in, k, k, k) equal to the sparse kernel: W[index(d)] -> [:, :, d + k//2]."""
    k = conv.kernel_size
    w = torch.zeros(conv.out_channels, conv.in_channels, k, k, k)
    shift = k // 2 if k % 2 else 0
    for i, (dx, dy, dz) in enumerate(spec_offsets(k, conv.offset_order)):
        w[:, :, dx + shift, dy + shift, dz + shift] = conv.kernel[i].detach().T
    return w


def transposed_weight(conv: SparseConv3d) -> torch.Tensor:
    """conv_transpose3d weight (C_in, C_out, 2, 2, 2) equal to the sparse transposed kernel."""
    w = torch.zeros(conv.in_channels, conv.out_channels, 2, 2, 2)
    for i, (dx, dy, dz) in enumerate(spec_offsets(2, conv.offset_order)):
        w[:, :, dx, dy, dz] = conv.kernel[i].detach()
    return w


def grid(n: int, origin: int = 0) -> torch.Tensor:
    """(n^3, 3) coordinates of a full cube, x slowest (= dense [x, y, z] layout when flattened)."""
    r = torch.arange(n) + origin
    return torch.stack(torch.meshgrid(r, r, r, indexing="ij"), dim=-1).reshape(-1, 3)


def to_dense(feats: torch.Tensor, n: int) -> torch.Tensor:
    """(n^3, C) features on :func:`grid` order -> (1, C, n, n, n)."""
    return feats.T.reshape(1, -1, n, n, n)


def to_rows(dense: torch.Tensor) -> torch.Tensor:
    """(1, C, n, n, n) -> (n^3, C) in :func:`grid` order."""
    return dense[0].reshape(dense.shape[1], -1).T


@pytest.mark.parametrize("order", ORDERS)
def test_kernel_offsets_follow_the_documented_orders(order):
    for k in (1, 2, 3, 5):
        assert [tuple(d) for d in kernel_offsets(k, order).tolist()] == spec_offsets(k, order)
    # hand-written: the two libraries differ only for even kernels
    assert kernel_offsets(3, order)[:2].tolist() == [[-1, -1, -1], [0, -1, -1]]
    assert kernel_offsets(3, order)[13].tolist() == [0, 0, 0]
    second = [0, 0, 1] if order == "torchsparse" else [1, 0, 0]
    assert kernel_offsets(2, order)[1].tolist() == second


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("k", [1, 3, 5])
def test_stride1_on_a_full_grid_equals_conv3d(order, k):
    torch.manual_seed(k)
    n, cin, cout = 5, 3, 4
    feats = torch.randn(n**3, cin)
    conv = SparseConv3d(cin, cout, k, offset_order=order)
    out = conv(collate([SparseScan(grid(n), feats)]))
    weight = dense_weight(conv) if k > 1 else conv.kernel.detach().T[:, :, None, None, None]
    expected = to_rows(F.conv3d(to_dense(feats, n), weight, padding=k // 2))
    torch.testing.assert_close(out.feats, expected, rtol=1e-5, atol=1e-5)
    assert out.stride == 1 and torch.equal(out.coords[:, 1:], grid(n))


@pytest.mark.parametrize("order", ORDERS)
def test_stride2_and_transposed_on_a_full_grid_equal_dense(order):
    torch.manual_seed(1)
    n, cin, cout = 6, 3, 5
    feats = torch.randn(n**3, cin)
    x = collate([SparseScan(grid(n), feats)])
    down = SparseConv3d(cin, cout, 2, 2, order)
    y = down(x)
    expected = F.conv3d(to_dense(feats, n), dense_weight(down), stride=2)
    assert y.stride == 2 and torch.equal(y.coords[:, 1:], 2 * grid(n // 2))
    torch.testing.assert_close(y.feats, to_rows(expected), rtol=1e-5, atol=1e-5)

    # a stride-1 conv at tensor stride 2 is a conv on the coarse grid
    mid = SparseConv3d(cout, cout, 3, 1, order)
    z = mid(y)
    torch.testing.assert_close(
        z.feats, to_rows(F.conv3d(expected, dense_weight(mid), padding=1)), rtol=1e-4, atol=1e-5
    )

    up = SparseConv3d(cout, cin, 2, 2, order, transposed=True)
    u = up(z)
    dense_up = F.conv_transpose3d(F.conv3d(expected, dense_weight(mid), padding=1), transposed_weight(up), stride=2)
    assert u.stride == 1 and u.coords is x.coords
    torch.testing.assert_close(u.feats, to_rows(dense_up), rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("order", ORDERS)
def test_sparse_grid_with_negative_coordinates_equals_masked_dense(order):
    """Submanifold conv = dense conv of the zero-filled grid read at the occupied voxels; batches do not mix."""
    torch.manual_seed(2)
    n, origin, cin, cout = 8, -4, 2, 3
    coords = grid(n, origin)
    mask = torch.rand(len(coords)) < 0.3
    scans = [SparseScan(coords[mask], torch.randn(int(mask.sum()), cin)) for _ in range(2)]
    x = collate(scans)
    conv = SparseConv3d(cin, cout, 3, offset_order=order)
    down = SparseConv3d(cin, cout, 2, 2, order)
    y, d = conv(x), down(x)
    for b, scan in enumerate(scans):
        full = torch.zeros(n**3, cin)
        full[mask] = scan.feats
        dense = to_dense(full, n)
        expected = to_rows(F.conv3d(dense, dense_weight(conv), padding=1))[mask]
        torch.testing.assert_close(y.feats[y.batch == b], expected, rtol=1e-5, atol=1e-5)
        # stride 2: outputs exactly at the occupied parents floor(c / 2) * 2
        parents = torch.unique(torch.div(scan.coords, 2, rounding_mode="floor") * 2, dim=0)
        assert torch.equal(d.coords[d.batch == b, 1:], parents)
        coarse = to_rows(F.conv3d(dense, dense_weight(down), stride=2))  # coarse grid from origin
        index = ((parents - origin) // 2) @ torch.tensor([(n // 2) ** 2, n // 2, 1])
        torch.testing.assert_close(d.feats[d.batch == b], coarse[index], rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("order", ORDERS)
def test_one_offset_kernel_reads_the_neighbour_at_plus_offset(order):
    """Hand case: a kernel that is zero except at offset (1, 0, 0) copies x[c + (1, 0, 0)] into out[c]."""
    coords = torch.tensor([[0, 0, 0], [1, 0, 0], [5, 5, 5]])
    feats = torch.tensor([[1.0], [2.0], [3.0]])
    conv = SparseConv3d(1, 1, 3, offset_order=order)
    with torch.no_grad():
        conv.kernel.zero_()
        conv.kernel[spec_offsets(3, order).index((1, 0, 0))] = 1.0
    out = conv(collate([SparseScan(coords, feats)]))
    assert out.feats[:, 0].tolist() == [2.0, 0.0, 0.0]


def test_gradients_match_finite_differences():
    torch.manual_seed(3)
    coords = grid(4)[torch.rand(64) < 0.6]
    x = collate([SparseScan(coords, torch.zeros(len(coords), 2))])
    convs = [SparseConv3d(2, 3, 3).double(), SparseConv3d(3, 2, 2, 2).double(),
             SparseConv3d(2, 2, 2, 2, transposed=True).double()]

    def run(feats, *kernels):
        y = x.replace(feats)
        for conv, kernel in zip(convs, kernels):
            y = torch.func.functional_call(conv, {"kernel": kernel}, (y,))
        return y.feats

    inputs = [torch.randn(len(coords), 2, dtype=torch.float64, requires_grad=True)]
    inputs += [c.kernel.detach().clone().requires_grad_() for c in convs]
    assert torch.autograd.gradcheck(run, inputs)


def test_global_pooling_per_scan():
    torch.manual_seed(4)
    scans = [SparseScan(grid(2) + i, torch.rand(8, 3)) for i in range(3)]
    x = collate(scans)
    feats = [s.feats.numpy() for s in scans]
    np.testing.assert_allclose(global_mean(x).numpy(), [f.mean(0) for f in feats], rtol=1e-6)
    np.testing.assert_allclose(global_max(x.feats, x.batch, 3).numpy(), [f.max(0) for f in feats])
    p = torch.tensor([3.0])
    gem = [np.mean(np.clip(f, 1e-6, None) ** 3, axis=0) ** (1 / 3) for f in feats]
    np.testing.assert_allclose(global_gem(x, p, 1e-6).detach().numpy(), gem, rtol=1e-5)


def test_batch_norm_key_names():
    assert set(SparseBatchNorm(4).state_dict()) == {"weight", "bias", "running_mean", "running_var",
                                                    "num_batches_tracked"}
    assert set(MinkowskiBatchNorm(4).state_dict()) == {"bn.weight", "bn.bias", "bn.running_mean",
                                                       "bn.running_var", "bn.num_batches_tracked"}


def test_bad_inputs_are_rejected():
    with pytest.raises(ValueError, match="scan 1 has no voxels"):
        collate([SparseScan(grid(2), torch.ones(8, 1)), SparseScan(torch.zeros(0, 3), torch.zeros(0, 1))])
    with pytest.raises(ValueError, match="feature channels"):
        collate([SparseScan(grid(2), torch.ones(8, 1)), SparseScan(grid(2), torch.ones(8, 2))])
    with pytest.raises(ValueError, match="duplicate"):
        SparseConv3d(1, 1, 3)(collate([SparseScan(torch.zeros(2, 3), torch.ones(2, 1))]))
    with pytest.raises(ValueError, match="unsupported"):
        SparseConv3d(1, 1, 3, stride=2)
    with pytest.raises(ValueError, match="offset_order"):
        SparseConv3d(1, 1, 3, offset_order="spconv")
    with pytest.raises(ValueError, match="no cached coordinates"):
        SparseConv3d(1, 1, 2, 2, transposed=True)(collate([SparseScan(grid(2), torch.ones(8, 1))]))
