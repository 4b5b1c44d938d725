import numpy as np
import pytest

from qcsa.config import ConfigError, validate_config
from qcsa.descriptors import Descriptor
from qcsa.descriptors.registry import BUILTINS, DescriptorKindError, build_descriptor, resolve_kind, validate_params
from qcsa.scores.compute import score_matrix
from tests.plugin_descriptor import RangeHistogram

PLUGIN = "tests.plugin_descriptor:RangeHistogram"
BUILTIN_LIST = r"\(lidar_iris, logg3d_net, minkloc3d_v2, ndt_map_code, overlap_transformer, ring_pp, scan_context_pp\)"


def test_every_configured_builtin_builds(default_config):
    entries = default_config["descriptors"]
    assert set(entries) == set(BUILTINS) == {
        "lidar_iris", "scan_context_pp", "ndt_map_code", "ring_pp", "overlap_transformer", "logg3d_net", "minkloc3d_v2"
    }
    for name, entry in entries.items():
        descriptor = build_descriptor(entry["kind"], entry["params"])
        assert isinstance(descriptor, BUILTINS[name])


@pytest.mark.parametrize(
    ("kind", "message"),
    [
        ("scan_context", rf"unknown descriptor kind 'scan_context': expected a built-in {BUILTIN_LIST} or"),
        ("tests.plugin_descriptor.RangeHistogram", "unknown descriptor kind"),
        ("no_such_package.module:Thing", r"cannot import module 'no_such_package.module'.*Built-ins: lidar_iris"),
        ("tests.plugin_descriptor:Missing", "has no class 'Missing'"),
        ("qcsa.io.sequence:Sequence", r"must subclass qcsa.descriptors.Descriptor"),
        ("tests.plugin_descriptor:Unfinished", "does not implement distances"),
    ],
)
def test_bad_kinds_are_refused(kind, message):
    with pytest.raises(DescriptorKindError, match=message):
        resolve_kind(kind)


def test_params_are_checked_and_converted_against_the_constructor():
    assert validate_params(PLUGIN, {"bins": "8", "max_range_m": "20"}) == {"bins": 8, "max_range_m": 20.0}
    with pytest.raises(ValueError, match=r"max_range_m: Field required; colour: unexpected parameter"):
        validate_params(PLUGIN, {"bins": 8, "colour": "red"})
    with pytest.raises(ValueError, match=r"bins: Input should be a valid integer"):
        validate_params(PLUGIN, {"bins": "many", "max_range_m": 20.0})
    with pytest.raises(ValueError, match=r"'ring_pp' \(RingPP: bev, cells.*bev: Input should be 'features' or"):
        validate_params("ring_pp", {"bev": "height"})


def test_plugin_runs_through_the_registry_and_the_score_matrix():
    descriptor = build_descriptor(PLUGIN, {"bins": 4, "max_range_m": 8.0})
    assert isinstance(descriptor, RangeHistogram) and isinstance(descriptor, Descriptor)
    rng = np.random.default_rng(0)
    scans = [rng.uniform(-radius, radius, (500, 3)) for radius in (2.0, 6.0, 2.0, 6.0)]
    descriptors, seconds = descriptor.compute_all(iter(scans))
    assert descriptors.shape == (4, 4) and seconds >= 0
    scores, yaw = score_matrix(descriptor, descriptors, exclusion=2)
    assert np.isnan(scores[1]).all() and np.isfinite(scores[3, :2]).all() and np.isnan(yaw).all()
    assert scores[3, 1] < scores[3, 0]  # the wide scan 3 is closer to the wide scan 1


def test_config_entries_are_validated(default_config):
    default_config["descriptors"]["mine"] = {"kind": PLUGIN, "params": {"bins": "16", "max_range_m": 20}}
    config = validate_config(default_config)
    assert config.descriptors["mine"].params == {"bins": 16, "max_range_m": 20.0}
    default_config["descriptors"]["bad"] = {"kind": "sc++", "params": {}}
    with pytest.raises(ConfigError, match=rf"'descriptors\.bad\.kind'.*built-in {BUILTIN_LIST}"):
        validate_config(default_config)
    default_config["descriptors"] = {}
    with pytest.raises(ConfigError, match=r"'descriptors': Dictionary should have at least 1 item"):
        validate_config(default_config)


def test_compute_all_refuses_inconsistent_descriptors():
    class Ragged(RangeHistogram):
        def compute(self, points):
            return np.zeros(len(points), np.float32)

    with pytest.raises(ValueError, match=r"descriptor of scan 1 is float32 \(3,\), scan 0 gave float32 \(2,\)"):
        Ragged(4, 8.0).compute_all([np.zeros((2, 3)), np.zeros((3, 3))])
