"""gate.cache_dir: null runs the gate job without a cache (every requested pair registered, nothing kept)."""

import numpy as np
import pandas as pd

from qcsa.config import GateConfig
from qcsa.gate.cache import run_gate
from tests.test_admission_top1 import corridor, gate_config  # noqa: F401 (corridor is a fixture)


def test_without_a_cache_every_pair_is_registered_and_nothing_is_written(corridor, tmp_path, monkeypatch):  # noqa: F811
    scans, _ = corridor
    config = gate_config("small_gicp")
    pairs, yaws = np.array([[2, 0], [4, 1]]), np.array([0.1, -0.15])
    monkeypatch.chdir(tmp_path)
    first = run_gate(None, scans, pairs, yaws, config, progress=False)
    again = run_gate(None, scans, pairs, yaws, config, progress=False)
    assert (first.n_registered, first.n_reused, again.n_registered, again.n_reused) == (2, 0, 2, 0)
    assert list(tmp_path.iterdir()) == []
    cached = run_gate(tmp_path / "cache" / "key.parquet", scans, pairs, yaws, config, progress=False)
    columns = ["q", "t", "init_yaw", "fitness", "inlier_rmse"]
    pd.testing.assert_frame_equal(first.table[columns], cached.table[columns])


def test_cache_dir_defaults_to_gate_cache_and_accepts_null():
    settings = gate_config("small_gicp").model_dump()
    assert GateConfig.model_validate({k: v for k, v in settings.items() if k != "cache_dir"}).cache_dir == "gate_cache"
    assert GateConfig.model_validate(settings | {"cache_dir": None}).cache_dir is None
