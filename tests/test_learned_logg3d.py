"""LoGG3D-Net: released key names and shapes, strict loading, SOP, point-voxel maps, input, gradients."""

import io

import numpy as np
import pytest
import torch

from qcsa.descriptors.learned.logg3d_net import LoGG3DNet, PointVoxelMaps, logg3d_input
from qcsa.descriptors.learned.sparse import SparseConv3d, SparseScan, collate
from tests.synthetic_scans import pillars

# Spec §6: cs = int(0.64 * [32, 32, 64, 128, 256, 256, 128, 96, 96]), 4 input features, 16-D points.
CS = [20, 20, 40, 81, 163, 163, 81, 61, 61]


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _bn(prefix: str, c: int) -> dict:
    shapes = {f"{prefix}.{name}": (c,) for name in ("weight", "bias", "running_mean", "running_var")}
    return shapes | {f"{prefix}.num_batches_tracked": ()}


def _residual(prefix: str, cin: int, cout: int) -> dict:
    shapes = {f"{prefix}.net.0.kernel": (27, cin, cout), f"{prefix}.net.3.kernel": (27, cout, cout)}
    shapes |= _bn(f"{prefix}.net.1", cout) | _bn(f"{prefix}.net.4", cout)
    if cin != cout:
        shapes |= {f"{prefix}.downsample.0.kernel": (cin, cout)} | _bn(f"{prefix}.downsample.1", cout)
    return shapes


def released_shapes() -> dict:
    """key -> shape of the released ``model_state_dict`` (spec §6), written out from the architecture."""
    s = {"spvcnn.stem.0.kernel": (27, 4, CS[0]), "spvcnn.stem.3.kernel": (27, CS[0], CS[0])}
    s |= _bn("spvcnn.stem.1", CS[0]) | _bn("spvcnn.stem.4", CS[0])
    widths = [CS[0], CS[1], CS[2], CS[3], CS[4]]
    for i in range(1, 5):
        cin, cout = widths[i - 1], widths[i]
        s |= {f"spvcnn.stage{i}.0.net.0.kernel": (8, cin, cin)} | _bn(f"spvcnn.stage{i}.0.net.1", cin)
        s |= _residual(f"spvcnn.stage{i}.1", cin, cout) | _residual(f"spvcnn.stage{i}.2", cout, cout)
    ups = [(CS[4], CS[5], CS[3]), (CS[5], CS[6], CS[2]), (CS[6], CS[7], CS[1]), (CS[7], CS[8], CS[0])]
    for j, (cin, cout, skip) in enumerate(ups, start=1):
        s |= {f"spvcnn.up{j}.0.net.0.kernel": (8, cin, cout)} | _bn(f"spvcnn.up{j}.0.net.1", cout)
        s |= _residual(f"spvcnn.up{j}.1.0", cout + skip, cout) | _residual(f"spvcnn.up{j}.1.1", cout, cout)
    s |= {"spvcnn.classifier.0.weight": (16, CS[8]), "spvcnn.classifier.0.bias": (16,)}
    for t, (cin, cout) in enumerate([(CS[0], CS[4]), (CS[4], CS[6]), (CS[6], CS[8])]):
        s |= {f"spvcnn.point_transforms.{t}.0.weight": (cout, cin), f"spvcnn.point_transforms.{t}.0.bias": (cout,)}
        s |= _bn(f"spvcnn.point_transforms.{t}.1", cout)
    # SOP's unused fc layers: (4096, 2048, 1024) scaled by 256 / 4096
    s |= {"sop.fc1.weight": (128, 256), "sop.fc1.bias": (128,), "sop.fc2.weight": (64, 128), "sop.fc2.bias": (64,)}
    return s


def random_state(seed: int) -> dict:
    """A state dict with the released keys and random values (positive running variances)."""
    g = torch.Generator().manual_seed(seed)
    state = {}
    for key, shape in released_shapes().items():
        if key.endswith("num_batches_tracked"):
            state[key] = torch.tensor(7)
        elif key.endswith("running_var"):
            state[key] = 0.5 + torch.rand(shape, generator=g)
        else:
            state[key] = 0.2 * torch.randn(shape, generator=g)
    return state


def scans(count: int = 2) -> list[SparseScan]:
    rng = np.random.default_rng(0)
    out = []
    for seed in range(count):
        xyz = pillars(seed, n=12, points_per_pillar=60)
        out.append(logg3d_input(np.column_stack([xyz, rng.uniform(0, 1, len(xyz))]), 0.1))
    return out


def test_state_dict_has_exactly_the_released_keys_and_shapes():
    expected = released_shapes()
    got = {k: tuple(v.shape) for k, v in LoGG3DNet().state_dict().items()}
    assert set(got) == set(expected)
    assert got == expected


def test_released_state_loads_strictly_and_reproduces_the_output():
    batch = collate(scans())
    source = LoGG3DNet().eval()
    source.load_state_dict(random_state(0), strict=True)
    buffer = io.BytesIO()
    torch.save({"epoch": 1, "model_state_dict": source.state_dict()}, buffer)  # the release's layout
    buffer.seek(0)
    target = LoGG3DNet().eval()
    target.load_state_dict(torch.load(buffer, weights_only=True)["model_state_dict"], strict=True)
    with torch.inference_mode():
        a, b, fresh = source(batch), target(collate(scans())), LoGG3DNet().eval()(batch)
    assert a.shape == (2, 256) and a.dtype == torch.float64
    torch.testing.assert_close(a, b, rtol=0, atol=0)
    np.testing.assert_allclose(torch.linalg.norm(a, dim=1).numpy(), 1.0, rtol=1e-12)
    assert (a - fresh).abs().max() > 1e-3  # the loaded weights matter


def test_batched_scans_equal_single_scans():
    model = LoGG3DNet().eval()
    model.load_state_dict(random_state(1))
    items = scans(3)
    with torch.inference_mode():
        together = model(collate(items))
        alone = torch.cat([model(collate([s])) for s in items])
    torch.testing.assert_close(together, alone, rtol=1e-5, atol=1e-6)


def test_sop_is_the_svd_square_root_of_the_max_outer_product():
    model = LoGG3DNet()
    feats = torch.randn(30, 16)
    out = model.sop(feats, torch.zeros(30, dtype=torch.int64), 1)[0].numpy()
    f = feats.numpy().astype(np.float64)
    pooled = np.max(f[:, :, None] * f[:, None, :], axis=0)
    u, s, vh = np.linalg.svd(pooled)
    root = (u * np.sqrt(s)) @ vh
    np.testing.assert_allclose(out, root.ravel() / np.linalg.norm(root), rtol=1e-5, atol=1e-7)


def test_trilinear_point_features_renormalise_over_present_voxels():
    """Points 0..3 on a line, voxels at stride 2 at x = 0 and 2: point 1 -> mean, point 3 -> voxel 2 only."""
    coords = torch.tensor([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0]])
    x = collate([SparseScan(coords, torch.zeros(4, 1))])
    coarse = SparseConv3d(1, 1, 2, 2)(x)
    assert coarse.coords[:, 1].tolist() == [0, 2]
    maps = PointVoxelMaps(x, 1e-8)
    values = maps.to_points(coarse.replace(torch.tensor([[10.0], [20.0]])))[:, 0]
    torch.testing.assert_close(values, torch.tensor([10.0, 15.0, 20.0, 20.0]))
    means = maps.to_voxels(torch.tensor([[1.0], [2.0], [3.0], [5.0]]), coarse).feats[:, 0]
    assert means.tolist() == [1.5, 4.0]


def test_one_backward_step_changes_the_output():
    torch.manual_seed(0)
    model = LoGG3DNet()
    items = scans(2)
    with torch.no_grad():
        before = model.eval()(collate(items))
    model.train()
    out = model(collate(items))
    loss = (out[0] * out[1]).sum()
    loss.backward()
    grads = {k: p.grad for k, p in model.named_parameters()}
    assert all(g is None or torch.isfinite(g).all() for g in grads.values())
    assert grads["spvcnn.stem.0.kernel"].abs().sum() > 0 and grads["spvcnn.up4.1.1.net.3.kernel"].abs().sum() > 0
    torch.optim.SGD(model.parameters(), lr=0.1).step()
    with torch.no_grad():
        after = model.eval()(collate(items))
    assert (after - before).abs().max() > 1e-4


def test_input_keeps_the_first_point_of_each_voxel():
    points = np.array([
        [0.31, 0.02, 0.0, 0.5],   # voxel (3, 0, 0) first
        [0.29, -0.04, 0.01, 0.9],  # same voxel, dropped
        [-0.2, 0.0, 0.0, 0.1],    # voxel (-2, 0, 0) -> min
        [0.05, 0.0, 0.0, 0.7],    # round(0.5) = 0 (half to even) -> voxel (0, 0, 0)
    ])
    scan = logg3d_input(points, 0.1)
    assert scan.coords.tolist() == [[0, 0, 0], [2, 0, 0], [5, 0, 0]]  # shifted by the minimum (-2, 0, 0)
    np.testing.assert_allclose(scan.feats.numpy(), points[[2, 3, 0]].astype(np.float32))
    no_intensity = logg3d_input(points[:, :3], 0.1)
    assert no_intensity.feats[:, 3].tolist() == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError, match="voxel_m"):
        logg3d_input(points, 0.0)
    with pytest.raises(ValueError, match="non-empty"):
        logg3d_input(np.zeros((0, 3)), 0.1)
