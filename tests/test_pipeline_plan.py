"""The experiment plan (qcsa.pipeline.plan) of hand-made configs: what the rule files enumerate."""

import copy

import pytest
import yaml

from qcsa.config import validate_config
from qcsa.pipeline.plan import ROBUST_BACKEND_KEYS, PlanError, SensitivityRow, experiment_plan
from tests.conftest import ROOT

DEFAULT = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())


def _plan(**sections):
    raw = copy.deepcopy(DEFAULT)
    for section, values in sections.items():
        raw[section] = values if values is None else {**raw[section], **values}
    return experiment_plan(validate_config(raw))


def test_sweeps_make_one_variant_per_value_besides_the_main_point():
    plan = _plan(qcsa={"delta": 0.3, "horizon": [5, 11]}, sweeps={"delta": [0.2, 0.3], "horizon": [[5, 7], [5, 11]]})
    assert plan.main_horizon == "h5-11" and plan.horizons == {"h5-11": [5, 11], "h5-7": [5, 7]}
    assert plan.qcsa_proposals == {"h5-11": "qcsa", "h5-7": "qcsa_h5-7"}
    assert list(plan.qcsa_policies) == ["qcsa", "qcsa_gate_off", "qcsa_delta0.2", "qcsa_h5-7"]
    assert plan.qcsa_policies["qcsa_delta0.2"].as_params() == {
        "delta": 0.2, "horizon": "h5-11", "gate_on": True, "proposals": "qcsa"}  # fmt: skip
    assert plan.qcsa_policies["qcsa_h5-7"].proposals == "qcsa_h5-7"
    assert not plan.qcsa_policies["qcsa_gate_off"].gate_on
    assert plan.loosest_delta == 0.3
    assert plan.sensitivity_rows == [
        SensitivityRow("delta", "0.20", "qcsa_delta0.2"),
        SensitivityRow("delta", "0.30", "qcsa"),
        SensitivityRow("horizon", "[5,7]", "qcsa_h5-7"),
        SensitivityRow("horizon", "[5,11]", "qcsa"),
    ]


def test_the_gate_registers_every_proposal_table_once_in_catalogue_order():
    plan = _plan(sweeps={"delta": [0.4], "horizon": [[5, 9]]})
    assert plan.proposal_policies == ["top1", "qcsa", "qcsa_h5-9", "seqslam"]
    assert plan.loosest_delta == 0.4
    assert plan.factor_policies == [
        "top1", "top1_gate_off", "qcsa", "qcsa_gate_off", "qcsa_delta0.4", "qcsa_h5-9",
        "top1_score", "top1_fitness", "top1_run_balanced", "seqslam",
    ]  # fmt: skip
    assert plan.top1_factor_policies == {"top1": True, "top1_gate_off": False}


def test_table_lists_come_from_the_catalogue():
    plan = _plan()
    assert plan.lib_sparse_policies == ["qcsa", "top1"]
    assert plan.icp_dependence_policies == ["top1_gate_off", "top1", "qcsa_gate_off", "qcsa"]
    assert plan.same_budget_policies == ["top1_score", "top1_fitness", "top1_run_balanced", "seqslam", "qcsa"]
    assert plan.ate_attribution_policies == ["qcsa", "top1", "top1_score", "top1_fitness", "top1_run_balanced",
                                             "seqslam"]  # fmt: skip
    assert plan.funnel_proposal_policies == ["top1", "seqslam"]
    # The funnel's rows: the per-family policies (factor files per descriptor), then MapClosures' (one file each).
    assert plan.funnel_policies == ["qcsa", "top1", "seqslam", "map_closures", "map_closures_gicp"]
    assert plan.funnel_family_policies == ["qcsa", "top1", "seqslam"]
    assert plan.funnel_map_closures_policies == ["map_closures", "map_closures_gicp"]
    assert plan.llr_stages == ["llr_vanilla", "llr_hardneg", "llr_pair_quantile"]


def test_the_robust_study_reads_only_the_keys_of_its_back_ends():
    plan = _plan(robust_backends={"policies": ["qcsa_gate_off"], "backends": ["gaussian", "huber"]})
    assert plan.robust_policies == ["qcsa_gate_off"]
    assert plan.robust_backend_settings == {"huber_k": DEFAULT["robust_backends"]["huber_k"]}
    with pytest.raises(PlanError, match=r"'robust_backends.policies': no factor policy 'top2'"):
        _plan(robust_backends={"policies": ["qcsa", "top2"]})


def test_map_closures_policies_have_files_of_their_own_and_their_own_robust_rule():
    plan = _plan(robust_backends={"policies": ["qcsa", "map_closures_gicp"]})
    assert plan.map_closures_policies == {"map_closures": False, "map_closures_gicp": True}
    assert plan.map_closures_family == "map_closures" and plan.map_closures_proposals == "map_closures"
    # Not among the per-family policies: no generic pgo, factors or gate job reads a per-descriptor file of theirs.
    assert not set(plan.map_closures_policies) & set(plan.factor_policies)
    assert "map_closures" not in plan.proposal_policies
    assert plan.map_closures_table_policies == ["qcsa", "top1", "map_closures", "map_closures_gicp"]
    assert plan.robust_policies == ["qcsa", "map_closures_gicp"]
    assert plan.robust_family_policies == ["qcsa"] and plan.robust_map_closures_policies == ["map_closures_gicp"]
    assert _plan().robust_map_closures_policies == ["map_closures", "map_closures_gicp"]  # the default studies both


def test_a_descriptor_family_named_like_the_map_closures_files_is_refused():
    raw = copy.deepcopy(DEFAULT)
    raw["descriptors"]["map_closures"] = copy.deepcopy(raw["descriptors"]["scan_context_pp"])  # run_descriptors: all
    with pytest.raises(PlanError, match="'descriptors': 'map_closures' names the MapClosures policies' files"):
        experiment_plan(validate_config(raw))


def test_robust_backend_keys_are_the_parameters_each_back_end_reads():
    from qcsa.pgo.robust_backends import M_ESTIMATORS

    for backend, key in M_ESTIMATORS.items():
        assert ROBUST_BACKEND_KEYS[backend] == (key,)
    schema_backends = type(validate_config(DEFAULT).robust_backends).model_fields["backends"].annotation.__args__[0]
    assert set(ROBUST_BACKEND_KEYS) == set(schema_backends.__args__)


def test_the_transfer_plan_names_its_evaluations_and_refuses_a_route_too_short():
    plan = _plan().transfer
    assert plan.study and plan.source is None
    assert plan.evaluations == [f"{q}__{d}" for q, d in DEFAULT["transfer"]["pairs"]]
    assert plan.sequences == list(DEFAULT["transfer"]["routes"])
    assert not _plan(transfer=None).transfer.study
    routes = copy.deepcopy(DEFAULT["transfer"]["routes"])
    first = next(iter(routes))
    routes[first]["length_m"] = 3.0
    with pytest.raises(PlanError, match=rf"'transfer.routes.{first}.length_m': 3 m, too short"):
        _plan(transfer={"routes": routes})
