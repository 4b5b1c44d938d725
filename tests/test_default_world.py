"""The default library world has the statistics config/config.yaml states for it (issue 33): about the paper's
1,250 query groups per family over five sequences, an odometry-only worst ATE near its 2.2 m, mean near 0.58 m,
and the per-pass lateral offsets of the stated sigma; the former default (world_ideal_repeats) keeps its own."""

import pytest
import yaml

from qcsa.pipeline.worlds import merge_overlay
from qcsa.sim.statistics import route_statistics
from tests.conftest import ROOT


def _statistics(config: dict) -> list[dict]:
    routes = config["simulation"]["routes"]
    return [route_statistics(config, routes[seq]["seed"], routes[seq]["length_m"]) for seq in config["sequences"]]


@pytest.fixture(scope="module")
def default_statistics() -> tuple[dict, list[dict]]:
    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    return config, _statistics(config)


def test_query_groups_and_positive_pairs_match_the_papers_dataset(default_statistics):
    _, stats = default_statistics
    query_groups = sum(s["query_groups"] for s in stats)
    assert 0.9 * 1250 <= query_groups <= 1.1 * 1250, query_groups
    per_query = sum(s["positive_pairs"] for s in stats) / query_groups
    assert 0.38 * 0.8 <= per_query <= 0.38 * 1.2, per_query  # Table I: TP / R over the query groups
    assert all(s["positive_pairs"] >= 20 for s in stats)  # every LOSO fold has loops to calibrate on


def test_odometry_only_ate_matches_the_papers_dataset(default_statistics):
    _, stats = default_statistics
    ates = [s["odometry_ate_m"] for s in stats]
    assert 0.75 * 2.175 <= max(ates) <= 1.25 * 2.175, ates
    assert sum(ates) / len(ates) == pytest.approx(0.582, rel=0.1)


def test_lateral_offsets_have_the_stated_sigma(default_statistics):
    config, stats = default_statistics
    sigma = config["simulation"]["route"]["lateral_offset_sigma_m"]
    assert sigma == 0.10
    long_route = max(stats, key=lambda s: s["keyframes"])  # the 360 m route: about 100 correlation lengths
    assert long_route["lateral_offset_sigma_m"] == pytest.approx(sigma, rel=0.15)


def test_the_ideal_repeats_world_keeps_the_former_default():
    config = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    ideal = merge_overlay(config, yaml.safe_load((ROOT / "config" / "world_ideal_repeats.yaml").read_text()))
    routes = ideal["simulation"]["routes"]
    lib05 = route_statistics(ideal, routes["lib05"]["seed"], routes["lib05"]["length_m"])
    # The former dataset table: lib05 524 keyframes, odometry-only ATE 1.271 m; lateral offsets 8 cm.
    assert lib05["keyframes"] == 524
    assert lib05["odometry_ate_m"] == pytest.approx(1.271, abs=0.001)
    assert lib05["lateral_offset_sigma_m"] == pytest.approx(0.08, rel=0.15)
