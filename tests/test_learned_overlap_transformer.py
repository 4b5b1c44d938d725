"""OverlapTransformer: the released key table loads strictly, a reference forward from the spec, the projection."""

import math

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from qcsa.descriptors.learned.checkpoints import WeightsError, load_strict, shipped_state_dict
from qcsa.descriptors.learned.overlap_transformer import OverlapTransformerNet, range_image

# Released state dict of pretrained_overlap_transformer.pth.tar, from the spec (descriptors.md §5):
# conv (out, in, kh, 1) for conv1..conv11, batch norms of each width, convLast1/2, the unused linear
# (256 x 128*900), one transformer encoder layer, NetVLAD (1024 features, 64 clusters, 256 out), and
# the unused linear1..3 / bnl1..3.
CONVS = [(16, 1, 5), (32, 16, 3), (64, 32, 3), (64, 64, 3), (128, 64, 2)] + [(128, 128, 1)] * 6


def _bn(prefix, c):
    return {f"{prefix}.{k}": (c,) for k in ("weight", "bias", "running_mean", "running_var")} | {
        f"{prefix}.num_batches_tracked": ()
    }


def released_shapes():
    shapes = {}
    for i, (out, inp, kh) in enumerate(CONVS, start=1):
        shapes[f"conv{i}.weight"] = (out, inp, kh, 1)
        shapes |= _bn(f"bn{i}", out)
    shapes |= {"convLast1.weight": (256, 128, 1, 1), "convLast2.weight": (1024, 512, 1, 1)}
    shapes |= _bn("bnLast1", 256) | _bn("bnLast2", 1024)
    shapes |= {"linear.weight": (256, 115200), "linear.bias": (256,)}
    layer = "transformer_encoder.layers.0"
    shapes |= {
        f"{layer}.self_attn.in_proj_weight": (768, 256), f"{layer}.self_attn.in_proj_bias": (768,),
        f"{layer}.self_attn.out_proj.weight": (256, 256), f"{layer}.self_attn.out_proj.bias": (256,),
        f"{layer}.linear1.weight": (1024, 256), f"{layer}.linear1.bias": (1024,),
        f"{layer}.linear2.weight": (256, 1024), f"{layer}.linear2.bias": (256,),
        f"{layer}.norm1.weight": (256,), f"{layer}.norm1.bias": (256,),
        f"{layer}.norm2.weight": (256,), f"{layer}.norm2.bias": (256,),
    }  # fmt: skip
    shapes |= {
        "net_vlad.cluster_weights": (1024, 64), "net_vlad.cluster_weights2": (1, 1024, 64),
        "net_vlad.hidden1_weights": (65536, 256), "net_vlad.cluster_biases": (64,),
        "net_vlad.context_gating.gating_weights": (256, 256), "net_vlad.context_gating.gating_biases": (256,),
    }  # fmt: skip
    shapes |= _bn("net_vlad.bn2", 256)
    for i in (1, 2, 3):
        shapes |= {f"linear{i}.weight": (256, 256), f"linear{i}.bias": (256,)} | _bn(f"bnl{i}", 256)
    return shapes


def random_state(seed=0):
    """A state dict with the released keys and shapes and random values (weights scaled to stay O(1))."""
    generator = torch.Generator().manual_seed(seed)
    state = {}
    for key, shape in released_shapes().items():
        if key.endswith("num_batches_tracked"):
            state[key] = torch.tensor(0)
        elif key.endswith("running_var") or ("norm" in key and key.endswith("weight")):
            state[key] = 1.0 + 0.1 * torch.rand(shape, generator=generator)
        else:
            fan_in = math.prod(shape[1:]) if len(shape) > 1 else shape[0]
            state[key] = torch.randn(shape, generator=generator) / math.sqrt(fan_in)
    return state


def reference_forward(state, images):
    """The network of the spec written out from the raw state dict (no module of the package)."""
    x = images
    for i in range(1, len(CONVS) + 1):
        x = F.relu(F.conv2d(x, state[f"conv{i}.weight"], stride=(1 if i == 1 else 2, 1)))
    assert x.shape[2] == 1
    local = F.relu(F.conv2d(x, state["convLast1.weight"]))[:, :, 0, :].transpose(1, 2)  # (B, W, 256)
    p = "transformer_encoder.layers.0."
    q, k, v = (local @ state[p + "self_attn.in_proj_weight"].T + state[p + "self_attn.in_proj_bias"]).chunk(3, -1)
    heads = [
        torch.softmax(qh @ kh.transpose(1, 2) / math.sqrt(64), dim=-1) @ vh
        for qh, kh, vh in zip(q.split(64, -1), k.split(64, -1), v.split(64, -1))
    ]
    attention = torch.cat(heads, -1) @ state[p + "self_attn.out_proj.weight"].T + state[p + "self_attn.out_proj.bias"]
    h = F.layer_norm(local + attention, (256,), state[p + "norm1.weight"], state[p + "norm1.bias"])
    ff = F.relu(h @ state[p + "linear1.weight"].T + state[p + "linear1.bias"]) @ state[p + "linear2.weight"].T
    h = F.layer_norm(h + ff + state[p + "linear2.bias"], (256,), state[p + "norm2.weight"], state[p + "norm2.bias"])
    both = torch.cat([local, h], -1)  # (B, W, 512)
    features = F.normalize(F.relu(both @ state["convLast2.weight"][:, :, 0, 0].T), dim=-1)  # (B, W, 1024)
    a = torch.softmax(features @ state["net_vlad.cluster_weights"] + state["net_vlad.cluster_biases"], -1)
    vlad = torch.einsum("bnk,bnf->bfk", a, features) - a.sum(1)[:, None, :] * state["net_vlad.cluster_weights2"]
    vlad = F.normalize(F.normalize(vlad, dim=1).reshape(len(images), -1), dim=1)
    out = vlad @ state["net_vlad.hidden1_weights"]
    gating = "net_vlad.context_gating"
    gate = torch.sigmoid(out @ state[f"{gating}.gating_weights"] + state[f"{gating}.gating_biases"])
    return F.normalize(out * gate, dim=1)


@pytest.fixture(scope="module")
def released_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("ot") / "pretrained_overlap_transformer.pth.tar"
    state = random_state()
    torch.save({"epoch": 7, "state_dict": state, "optimizer": {}}, path)
    return path, state


def test_model_keys_and_shapes_are_the_released_ones():
    model = {k: tuple(v.shape) for k, v in OverlapTransformerNet(64).state_dict().items()}
    assert model == released_shapes()


def test_released_table_loads_strictly_and_matches_the_reference_forward(released_file):
    path, state = released_file
    net = OverlapTransformerNet(64)
    origin = load_strict(net, path)
    assert origin.text.startswith("released pretrained_overlap_transformer.pth.tar (sha256 ")
    images = torch.randint(0, 40, (2, 1, 64, 24)).float()
    with torch.inference_mode():
        out = net.eval()(images)
    expected = reference_forward(state, images)
    assert out.shape == (2, 256)
    torch.testing.assert_close(out, expected, atol=2e-5, rtol=1e-4)
    assert torch.allclose(out.norm(dim=1), torch.ones(2))


def test_a_missing_or_renamed_key_is_refused_with_its_name(released_file, tmp_path):
    _, state = released_file
    broken = dict(state)
    broken["conv12.weight"] = broken.pop("conv11.weight")
    path = tmp_path / "broken.pth"
    torch.save({"state_dict": broken}, path)
    expected = r"broken\.pth.*missing keys: conv11\.weight.*unexpected keys: conv12\.weight"
    with pytest.raises(WeightsError, match=expected):
        load_strict(OverlapTransformerNet(64), path)


def test_circular_column_shift_leaves_the_descriptor_unchanged():
    torch.manual_seed(3)
    net = OverlapTransformerNet(64).eval()
    image = torch.randint(0, 30, (1, 1, 64, 40)).float()
    with torch.inference_mode():
        out = net(torch.cat([image, torch.roll(image, 13, dims=3)]))
    torch.testing.assert_close(out[0], out[1], atol=1e-6, rtol=0)


PROJECTION = dict(height=64, width=900, fov_up_deg=3.0, fov_down_deg=-25.0, max_range_m=80.0, range_unit_m=1.0)


def test_projection_pixel_nearest_wins_and_uint8_rounding():
    points = np.array(
        [
            [20.0, 0.0, 0.0],  # far, same pixel as the next one
            [10.0, 0.0, 0.0],  # ahead, level: u = 450, v = floor((1 - 25/28) * 64) = 6
            [0.0, 12.5, 0.0],  # left: u = floor(0.25 * 900) = 225; 12.5 rounds to even 12
            [0.0, -12.6, 0.0],  # right: u = 675; 12.6 -> 13
            [90.0, 0.0, 0.0],  # beyond max_range_m: dropped
        ]
    )
    image = range_image(points, **PROJECTION)
    assert image.dtype == np.uint8 and image.shape == (64, 900)
    assert (image[6, 450], image[6, 225], image[6, 675]) == (10, 12, 13)
    assert np.count_nonzero(image) == 3
    # Top of the field of view -> row 0; below it clamps to the last row; range unit 0.1 m.
    up = np.array([[10.0 * math.cos(math.radians(2.9)), 0.0, 10.0 * math.sin(math.radians(2.9))]])
    assert range_image(up, **PROJECTION)[0, 450] == 10
    down = np.array([[1.26, 0.0, -3.0]])
    fine = range_image(down, **(PROJECTION | {"range_unit_m": 0.1}))
    assert fine[63, 450] == round(float(np.linalg.norm(down)) / 0.1)
    assert range_image(np.array([[300.0, 0, 0]]), **(PROJECTION | {"max_range_m": 400.0}))[6, 450] == 255


def test_projection_rotation_by_whole_columns_is_a_column_shift():
    rng = np.random.default_rng(0)
    width, n = 900, 2000
    column = rng.integers(0, width, n)
    azimuth = -np.pi + 2 * np.pi * (column + 0.5) / width  # pixel centres
    elevation = np.deg2rad(rng.uniform(-24, 2, n))
    r = rng.uniform(2, 30, n)
    horizontal = r * np.cos(elevation)
    xyz = np.column_stack([horizontal * np.cos(-azimuth), horizontal * np.sin(-azimuth), r * np.sin(elevation)])
    shift = 17
    angle = 2 * np.pi * shift / width
    c, s = math.cos(angle), math.sin(angle)
    rotated = xyz @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T
    assert np.array_equal(range_image(rotated, **PROJECTION), np.roll(range_image(xyz, **PROJECTION), -shift, axis=1))


def test_shipped_file_stores_the_unused_modules_as_zeros_and_gives_the_same_descriptors(tmp_path):
    torch.manual_seed(5)
    trained = OverlapTransformerNet(64).eval()
    path = tmp_path / "overlap_transformer.pt"
    torch.save(shipped_state_dict(trained), path)
    # The release's linear alone is 256 x 115200 float32 = 118 MB; the other weights about 75 MB.
    assert path.stat().st_size < 80e6
    loaded = OverlapTransformerNet(64)
    load_strict(loaded, path)
    assert float(loaded.linear.weight.detach().abs().sum()) == 0.0
    images = torch.randint(0, 40, (2, 1, 64, 24)).float()
    with torch.inference_mode():
        torch.testing.assert_close(loaded.eval()(images), trained(images), atol=0, rtol=0)
