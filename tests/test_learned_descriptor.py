"""The learned-descriptor wrappers: registry entries, strict checkpoint loading, batched extraction, distances."""

import hashlib
import subprocess
import sys

import numpy as np
import pytest
import torch

from qcsa.config import ConfigError, validate_config
from qcsa.descriptors.learned.checkpoints import WeightsError, load_strict, read_checkpoint, save_trained
from qcsa.descriptors.learned.descriptor import LearnedDescriptor
from qcsa.descriptors.registry import BUILTINS, build_descriptor
from tests.conftest import ROOT
from tests.synthetic_scans import default_params, pillars

FAMILIES = ("overlap_transformer", "logg3d_net", "minkloc3d_v2")


class Tiny(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.layer = torch.nn.Linear(3, 2)
        self.norm = torch.nn.BatchNorm1d(2)


def small_ot(**overrides):
    """The default OverlapTransformer entry at a small width (any width runs the released network), no weights."""
    params = default_params("overlap_transformer") | {"weights": None, "width": 48, "batch_size": 3} | overrides
    return build_descriptor("overlap_transformer", params)


def test_the_three_families_are_registered_learned_and_configured():
    for name in FAMILIES:
        assert issubclass(BUILTINS[name], LearnedDescriptor)
        descriptor = build_descriptor(name, default_params(name))
        # The default loads the shipped file.
        assert descriptor.weights == f"weights/{name}.pt" and descriptor.threads == 2
    assert BUILTINS["overlap_transformer"].metric == "euclidean"
    assert BUILTINS["logg3d_net"].metric == "cosine"
    assert BUILTINS["minkloc3d_v2"].metric == "cosine"  # the similarity its smooth-AP loss ranks by


@pytest.mark.parametrize("wrapper", [None, "state_dict", "model_state_dict"])
def test_released_wrappers_load_and_record_file_and_sha256(tmp_path, wrapper):
    source = Tiny()
    state = source.state_dict()
    path = tmp_path / "released.pth"
    torch.save(state if wrapper is None else {"epoch": 3, wrapper: state, "loss": 0.25}, path)
    target = Tiny()
    origin = load_strict(target, path)
    assert all(torch.equal(target.state_dict()[k], v) for k, v in state.items())
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    assert origin.sha256 == digest and origin.text == f"released released.pth (sha256 {digest[:12]})"


def test_missing_and_unexpected_keys_each_raise_with_names_and_file(tmp_path):
    state = Tiny().state_dict()
    missing = {k: v for k, v in state.items() if k != "norm.running_var"}
    torch.save({"state_dict": missing}, tmp_path / "missing.pth")
    with pytest.raises(WeightsError, match=r"missing\.pth.*missing keys: norm\.running_var") as error:
        load_strict(Tiny(), tmp_path / "missing.pth")
    assert "unexpected keys" not in str(error.value)
    torch.save({"model_state_dict": state | {"head.weight": torch.zeros(1)}}, tmp_path / "extra.pth")
    with pytest.raises(WeightsError, match=r"extra\.pth.*unexpected keys: head\.weight") as error:
        load_strict(Tiny(), tmp_path / "extra.pth")
    assert "missing keys" not in str(error.value)
    torch.save(state | {"layer.weight": torch.zeros(3, 3)}, tmp_path / "shape.pth")
    with pytest.raises(WeightsError, match=r"shape\.pth.*mis-shaped keys: layer\.weight \(3, 3\)"):
        load_strict(Tiny(), tmp_path / "shape.pth")
    (tmp_path / "junk.pth").write_bytes(b"not a checkpoint")
    with pytest.raises(WeightsError, match=r"junk\.pth: not a readable torch checkpoint"):
        load_strict(Tiny(), tmp_path / "junk.pth")


def test_trained_checkpoint_round_trip_names_its_training(tmp_path):
    descriptor = small_ot()
    descriptor.initialise(5)
    record = {"sequences": ["train01", "train02"], "steps": 7, "seed": 5}
    save_trained(descriptor.network, tmp_path / "ot.pt", record)
    assert read_checkpoint(tmp_path / "ot.pt")[1] == record
    other = small_ot(weights=str(tmp_path / "ot.pt"))
    scans = [pillars(seed) for seed in range(4)]
    expected, _ = descriptor.extract(scans, threads=1)
    got, _ = other.extract(scans, threads=1)  # loads ``weights`` on first use
    assert other.origin.text == "trained on train01, train02 (7 steps, seed 5)"
    np.testing.assert_allclose(got, expected, atol=1e-6)


def test_batched_extraction_equals_one_scan_at_a_time_and_restores_threads():
    descriptor = small_ot()
    descriptor.initialise(0)
    scans = [pillars(seed) for seed in range(7)]  # batches of 3, 3, 1
    threads = torch.get_num_threads()
    stacked, seconds = descriptor.extract(scans, threads=1)
    assert torch.get_num_threads() == threads
    assert stacked.shape == (7, 256) and stacked.dtype == np.float32 and seconds > 0
    singles = np.stack([descriptor.compute(points) for points in scans])
    np.testing.assert_allclose(stacked, singles, atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(stacked, axis=1), 1.0, atol=1e-5)


def test_without_weights_or_training_the_network_is_refused():
    with pytest.raises(RuntimeError, match="weights is null and no trained checkpoint was loaded"):
        small_ot().compute(pillars(0))
    with pytest.raises(ValueError, match="does not exist"):
        small_ot(weights="no/such/file.pth")


@pytest.mark.parametrize("family", FAMILIES)
def test_distances_are_the_family_metric_with_nan_yaw(family):
    descriptor = build_descriptor(family, default_params(family))
    rng = np.random.default_rng(1)
    q, d = rng.normal(size=(3, 256)).astype(np.float32), rng.normal(size=(5, 256)).astype(np.float32)
    scores, yaw = descriptor.distances(q, d)
    if descriptor.metric == "cosine":
        expected = 1 - (q @ d.T) / np.outer(np.linalg.norm(q, axis=1), np.linalg.norm(d, axis=1))
    else:
        expected = np.linalg.norm(q[:, None, :] - d[None, :, :], axis=2)
    assert scores.dtype == np.float32 and np.isnan(yaw).all() and yaw.shape == (3, 5)
    np.testing.assert_allclose(scores, expected, rtol=1e-5, atol=1e-5)
    with pytest.raises(ValueError, match="shape"):
        descriptor.distances(q[:, :10], d)


def test_null_weights_without_training_sequences_fail_config_validation(default_config):
    default_config["training_sequences"] = []
    default_config["descriptors"]["logg3d_net"]["params"]["weights"] = None
    for route in ("train01", "train02", "train03"):
        default_config["simulation"]["routes"].pop(route)
    with pytest.raises(ConfigError, match=r"weights: null.*training_sequences.*empty"):
        validate_config(default_config)


def test_scoring_a_learned_family_does_not_import_torch():
    """A score job builds the family from its config entry and calls ``distances`` (numpy): importing torch
    there (~2 s) would be paid by every score job of the family."""
    program = "\n".join(
        [
            "import sys, numpy as np, yaml",
            "from qcsa.descriptors.registry import build_descriptor",
            f"entries = yaml.safe_load(open({str(ROOT / 'config' / 'config.yaml')!r}))['descriptors']",
            f"for family in {FAMILIES!r}:",
            "    descriptor = build_descriptor(entries[family]['kind'], entries[family]['params'])",
            "    stack = np.random.default_rng(0).normal(size=(4, 256)).astype(np.float32)  # 256-D, all three",
            "    assert descriptor.distances(stack, stack)[0].shape == (4, 4)",
            "print('torch' in sys.modules)",
        ]
    )
    result = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, cwd=ROOT, check=True)
    assert result.stdout.strip() == "False"
