"""MinkLoc3Dv2: released key names and shapes, strict loading, ECA/GeM, the input regime, gradients."""

import io

import numpy as np
import pytest
import torch

from qcsa.descriptors.learned.minkloc3dv2 import MinkLoc3Dv2, minkloc_input
from qcsa.descriptors.learned.sparse import SparseScan, collate
from tests.synthetic_scans import pillars

# Spec §7: planes (64, 128, 64, 32), one ECA block per level, conv0 k5, 2 top-down steps, 256-D GeM.
PLANES = [64, 128, 64, 32]
DOWN_WIDTHS = [64, 64, 128, 64]  # width entering each level (kept by its k2 s2 conv)
ECA_KERNEL = {32: 3, 64: 3, 128: 5}


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _bn(prefix: str, c: int) -> dict:
    shapes = {f"{prefix}.bn.{name}": (c,) for name in ("weight", "bias", "running_mean", "running_var")}
    return shapes | {f"{prefix}.bn.num_batches_tracked": ()}


def released_shapes() -> dict:
    """key -> shape of the released raw state dict (spec §7), written out from the architecture."""
    s = {"backbone.conv0.kernel": (125, 1, 64)} | _bn("backbone.bn0", 64)
    for i, (cin, cout) in enumerate(zip(DOWN_WIDTHS, PLANES)):
        s |= {f"backbone.convs.{i}.kernel": (8, cin, cin)} | _bn(f"backbone.bn.{i}", cin)
        block = f"backbone.blocks.{i}.0"
        s |= {f"{block}.conv1.kernel": (27, cin, cout), f"{block}.conv2.kernel": (27, cout, cout)}
        s |= _bn(f"{block}.norm1", cout) | _bn(f"{block}.norm2", cout)
        s |= {f"{block}.eca.conv.weight": (1, 1, ECA_KERNEL[cout])}
        if cin != cout:
            s |= {f"{block}.downsample.0.kernel": (cin, cout)} | _bn(f"{block}.downsample.1", cout)
    s |= {"backbone.conv1x1.0.kernel": (32, 256), "backbone.conv1x1.1.kernel": (64, 256),
          "backbone.conv1x1.2.kernel": (128, 256)}
    s |= {"backbone.tconvs.0.kernel": (8, 256, 256), "backbone.tconvs.1.kernel": (8, 256, 256)}
    return s | {"pooling.pooling.p": (1,)}


def random_state(seed: int) -> dict:
    """A state dict with the released keys and random values (positive running variances, p near 3)."""
    g = torch.Generator().manual_seed(seed)
    state = {}
    for key, shape in released_shapes().items():
        if key.endswith("num_batches_tracked"):
            state[key] = torch.tensor(11)
        elif key.endswith("running_var"):
            state[key] = 0.5 + torch.rand(shape, generator=g)
        elif key == "pooling.pooling.p":
            state[key] = torch.tensor([2.5])
        else:
            state[key] = 0.2 * torch.randn(shape, generator=g)
    return state


def scans(count: int = 2, n_points: int = 4096) -> list[SparseScan]:
    return [minkloc_input(pillars(seed, n=20, points_per_pillar=300), n_points, 0.01, seed, 30.0, -0.7)
            for seed in range(count)]


def test_state_dict_has_exactly_the_released_keys_and_shapes():
    expected = released_shapes()
    got = {k: tuple(v.shape) for k, v in MinkLoc3Dv2().state_dict().items()}
    assert set(got) == set(expected)
    assert got == expected


def test_released_state_loads_strictly_and_reproduces_the_output():
    batch = collate(scans())
    source = MinkLoc3Dv2().eval()
    source.load_state_dict(random_state(0), strict=True)
    buffer = io.BytesIO()
    torch.save(source.state_dict(), buffer)  # the release's raw state dict
    buffer.seek(0)
    target = MinkLoc3Dv2().eval()
    target.load_state_dict(torch.load(buffer, weights_only=True), strict=True)
    with torch.inference_mode():
        a, b, fresh = source(batch), target(collate(scans())), MinkLoc3Dv2().eval()(batch)
    assert a.shape == (2, 256) and a.dtype == torch.float32
    torch.testing.assert_close(a, b, rtol=0, atol=0)
    assert (a > 0).all() and not torch.allclose(torch.linalg.norm(a, dim=1), torch.ones(2))  # GeM, not normalised
    assert (a - fresh).abs().max() > 1e-3


def test_batched_scans_equal_single_scans():
    model = MinkLoc3Dv2().eval()
    model.load_state_dict(random_state(1))
    items = scans(3)
    with torch.inference_mode():
        together = model(collate(items))
        alone = torch.cat([model(collate([s])) for s in items])
    torch.testing.assert_close(together, alone, rtol=1e-4, atol=1e-6)


def test_eca_gate_is_sigmoid_of_a_channel_conv_of_the_scan_mean():
    model = MinkLoc3Dv2()
    eca = model.backbone.blocks[1][0].eca
    feats = torch.rand(10, 128)
    x = collate([SparseScan(torch.arange(30).reshape(10, 3), feats)])
    kernel = eca.conv.weight.detach()[0, 0].numpy()
    mean = feats.mean(0).numpy()
    padded = np.pad(mean, 2)
    gate = 1 / (1 + np.exp(-np.array([padded[c:c + 5] @ kernel for c in range(128)])))
    np.testing.assert_allclose(eca(x).feats.detach().numpy(), feats.numpy() * gate, rtol=1e-5)


def test_one_backward_step_changes_the_output():
    torch.manual_seed(0)
    model = MinkLoc3Dv2()
    items = scans(2, n_points=2048)
    with torch.no_grad():
        before = model.eval()(collate(items))
    model.train()
    out = model(collate(items))
    ((out[0] - out[1]) ** 2).sum().backward()
    grads = {k: p.grad for k, p in model.named_parameters()}
    assert all(torch.isfinite(g).all() for g in grads.values())
    assert grads["backbone.conv0.kernel"].abs().sum() > 0 and grads["pooling.pooling.p"].abs().sum() > 0
    torch.optim.SGD(model.parameters(), lr=0.1).step()
    with torch.no_grad():
        after = model.eval()(collate(items))
    assert (after - before).abs().max() > 1e-5


def test_input_regime():
    rng = np.random.default_rng(5)
    cloud = np.column_stack([rng.uniform(-20, 20, (20000, 2)), rng.uniform(-1.0, 2.0, 20000)])
    fine = minkloc_input(cloud, 4096, 1e-5, seed=3, crop_radius_m=15.0, ground_z_m=-0.5)
    assert len(fine.coords) == 4096  # n_points drawn, none merged at a tiny step
    span = fine.coords.numpy() * 1e-5
    assert span.min() >= -1 - 1e-5 and span.max() < 1 and np.isclose(np.abs(span).max(), 1, atol=1e-4)

    scan = minkloc_input(cloud, 4096, 0.01, seed=3, crop_radius_m=15.0, ground_z_m=-0.5)
    assert scan.coords.min() >= -100 and scan.coords.max() <= 100 and scan.feats.shape == (len(scan.coords), 1)
    assert (scan.feats == 1).all() and len(torch.unique(scan.coords, dim=0)) == len(scan.coords)
    again = minkloc_input(cloud, 4096, 0.01, seed=3, crop_radius_m=15.0, ground_z_m=-0.5)
    other = minkloc_input(cloud, 4096, 0.01, seed=4, crop_radius_m=15.0, ground_z_m=-0.5)
    assert torch.equal(scan.coords, again.coords) and not torch.equal(scan.coords, other.coords)


def test_input_crop_ground_and_scaling_by_hand():
    """Two points survive the crop and the ground cut: centred at their mean, scaled so max |c| = 1, floored."""
    points = np.array([
        [1.0, 0.0, 0.0],
        [3.0, 0.0, 0.5],
        [50.0, 0.0, 0.0],   # beyond the crop radius
        [2.0, 0.0, -1.0],   # ground
    ])
    scan = minkloc_input(points, 10, 0.5, seed=0, crop_radius_m=10.0, ground_z_m=-0.5)
    # centred: (-1, 0, -0.25), (1, 0, 0.25); scale 1; floor(c / 0.5) -> (-2, 0, -1), (2, 0, 0)
    assert scan.coords.tolist() == [[-2, 0, -1], [2, 0, 0]]
    with pytest.raises(ValueError, match="points left"):
        minkloc_input(points, 10, 0.5, seed=0, crop_radius_m=0.5, ground_z_m=-0.5)
