"""The policy catalogue (qcsa.policies) against the tables, the rule files and the modules that compute policies."""

import re

import pytest

from qcsa.admission.llr_tests import LLR_STAGES
from qcsa.admission.same_budget import SPARSE_TOP1_RULES
from qcsa.diagnostics.funnel import FUNNEL_POLICIES
from qcsa.policies import (
    CATALOGUE,
    MAP_CLOSURES_RULE,
    TABLE_POLICIES,
    delta_variant,
    horizon_variant,
    label,
    policies_of_rule,
    policy,
    table_policies,
)
from qcsa.transfer.evaluation import TRANSFER_POLICIES
from qcsa.transfer.map_closures import MAP_CLOSURES_TRANSFER_POLICIES
from tests.conftest import ROOT

RULE_FILES = sorted((ROOT / "workflow" / "rules").glob("*.smk"))


def _rule_names() -> set[str]:
    return {name for path in RULE_FILES for name in re.findall(r"^\s*rule (\w+):", path.read_text(), re.M)}


def test_every_policy_a_table_lists_is_in_the_catalogue_once():
    for table, names in TABLE_POLICIES.items():
        assert len(set(names)) == len(names), table
        for name in names:
            assert name in CATALOGUE, (table, name)


def test_labels_are_unique_within_every_table_view():
    for table, names in TABLE_POLICIES.items():
        labels = [label(name, table) for name in names]
        assert len(set(labels)) == len(labels), (table, labels)


def test_every_factors_rule_and_proposal_table_exists_in_the_rule_files():
    rules = _rule_names()
    for entry in CATALOGUE.values():
        if entry.factors_rule is not None:
            assert entry.factors_rule in rules, entry
        if entry.proposals is not None:
            assert f"{entry.proposals}_proposals" in rules, entry


def test_the_computing_modules_list_the_catalogue_policies():
    assert sorted(SPARSE_TOP1_RULES) == sorted(policies_of_rule("sparse_top1_factors"))
    assert list(LLR_STAGES) == [n for n in table_policies("qcs_ablation") if policy(n).factors_rule is None]
    # The funnel's per-family policies; its MapClosures rows are the catalogue's MapClosures policies.
    funnel = table_policies("admission_funnel")
    assert list(FUNNEL_POLICIES) == [n for n in funnel if policy(n).factors_rule != MAP_CLOSURES_RULE]
    assert [n for n in funnel if policy(n).factors_rule == MAP_CLOSURES_RULE] == policies_of_rule(MAP_CLOSURES_RULE)
    # Table VI's descriptor-based rows, then its MapClosures rows (qcsa.transfer.map_closures).
    assert list(TRANSFER_POLICIES + MAP_CLOSURES_TRANSFER_POLICIES) == table_policies("helipr_fixed")
    assert list(MAP_CLOSURES_TRANSFER_POLICIES) == policies_of_rule(MAP_CLOSURES_RULE)


def test_rule_files_name_no_policy_list_of_their_own():
    """The rule files enumerate policies through PLAN (qcsa.pipeline.plan), never a literal list of names."""
    names = "|".join(map(re.escape, CATALOGUE))
    literal_list = re.compile(rf"\[\s*\"({names})\"\s*,")
    for path in RULE_FILES:
        assert not literal_list.search(path.read_text()), path.name


def test_variants_share_the_qcsa_entry_and_are_named_from_their_value():
    assert delta_variant(0.2) == "qcsa_delta0.2" and delta_variant(0.25) == "qcsa_delta0.25"
    assert horizon_variant("h5-9") == "qcsa_h5-9"
    assert policy("qcsa_delta0.2") is CATALOGUE["qcsa"] and policy("qcsa_h5-9") is CATALOGUE["qcsa"]
    with pytest.raises(KeyError, match="no policy 'top2'"):
        policy("top2")
    assert label("my_policy") == "my_policy"


def test_views_override_the_default_label_only_where_named():
    assert label("seqslam") == "SeqSLAM" and label("seqslam", "same_budget") == "SeqSLAM"
    assert label("seqslam", "admission_funnel") == "SeqSLAM (same budget)"
    assert label("map_closures_gicp", "admission_funnel") == "MapClosures+G-ICP"
    assert label("top1") == "Top1+G-ICP" and label("top1", "helipr_fixed") == "Top1"
