"""The policy catalogue: every loop-closure policy of the tables, in one place.

A policy is named by the folder its files carry (``results/<dataset>/factors/<name>/``, ``metrics/<name>/``, ...).
Its entry says how the tables label it, which rule family writes its factors, which proposal table the shared
gate registers for it and whether the gate's fitness/RMSE decision admits its factors. The tables' policy lists
(:data:`TABLE_POLICIES`) name entries of the catalogue, in the order the table shows them.

QCSA's sensitivity variants are made from the config by :func:`delta_variant` / :func:`horizon_variant`
(``qcsa_delta0.2``, ``qcsa_h5-9``); they share the ``qcsa`` entry's label and rule.

Adding a policy: one :class:`Policy` entry, its name in the tables that show it, a script and a rule writing
``factors/<name>/<descriptor>.parquet`` (docs/architecture.md, "Adding a policy").
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Policy:
    """One loop-closure policy.

    ``label`` is its name in the tables; ``labels`` overrides it in the views it names (a :data:`TABLE_POLICIES`
    key). ``method`` is its proposer's name in Table II's "method" column. ``factors_rule`` is the
    rule family that writes its factors (``top1_factors``, ``qcsa_factors``, ...; None for a policy that is not a
    factor policy, such as Table V's pair-level stages and Table VI's anchor-level baselines). ``proposals`` is
    the proposal table the gate registers for it (None: it proposes nothing to the gate). ``gate_on`` says whether
    the gate's fitness/RMSE decision admits its factors.
    """

    name: str
    label: str
    method: str
    factors_rule: str | None
    proposals: str | None
    gate_on: bool
    labels: dict[str, str] = field(default_factory=dict)

    def label_in(self, view: str) -> str:
        """The label this policy carries in ``view``."""
        return self.labels.get(view, self.label)


_ENTRIES = (
    Policy("top1", "Top1+G-ICP", "Top1", "top1_factors", "top1", True, {"helipr_fixed": "Top1"}),
    Policy("top1_gate_off", "Top1 (gate off)", "Top1", "top1_factors", "top1", False),
    Policy("qcsa", "QCSA", "QCSA", "qcsa_factors", "qcsa", True, {"qcs_ablation": "+ Query+segment"}),
    Policy("qcsa_gate_off", "QCSA (gate off)", "QCSA", "qcsa_factors", "qcsa", False),
    # Sparse Top1+G-ICP (Table IV): QCSA's budget cut from Top1's gated factors (qcsa.admission.same_budget).
    Policy("top1_score", "Top1+G-ICP score", "Top1", "sparse_top1_factors", None, True),
    Policy("top1_fitness", "Top1+G-ICP fitness", "Top1", "sparse_top1_factors", None, True),
    Policy("top1_run_balanced", "Top1+G-ICP run-balanced", "Top1", "sparse_top1_factors", None, True),
    Policy("seqslam", "SeqSLAM", "SeqSLAM", "seqslam_factors", "seqslam", True,
           {"admission_funnel": "SeqSLAM (same budget)"}),  # fmt: skip
    # Pair-level LLR stages of Table V (qcsa.admission.llr_tests): no geometry, no factors.
    Policy("llr_vanilla", "Vanilla LLR Test", "LLR", None, None, False),
    Policy("llr_hardneg", "HardNeg LLR Test", "LLR", None, None, False, {"qcs_ablation": "+ HN null"}),
    Policy(
        "llr_pair_quantile", "Pair-quantile LLR Test", "LLR", None, None, False, {"qcs_ablation": "+ Pair quantile"}
    ),
    # The reference without loop factors (Tables I and IV's first row, the robust study's odometry row).
    Policy("odometry", "Odometry only", "Odometry", None, None, False),
    # Table VI's anchor-level baseline (qcsa.transfer.evaluation): Top1 at QCSA's acceptance count.
    Policy("top1_same_acc", "Top1@same-Acc", "Top1", None, None, False),
    # MapClosures (PRBonn map-closures, issue 34): its closures between local maps, with its own inlier test and
    # measurement, or each closure's anchor pair checked by the shared G-ICP gate (and its measurement). It uses no
    # descriptor: its files carry MAP_CLOSURES_FAMILY in the descriptor slot (qcsa.admission.map_closures_factors).
    Policy("map_closures", "MapClosures", "MapClosures", "map_closures_factors", None, False),
    Policy("map_closures_gicp", "MapClosures+G-ICP", "MapClosures", "map_closures_factors", "map_closures", True),
)
#: Every policy by name.
CATALOGUE: dict[str, Policy] = {policy.name: policy for policy in _ENTRIES}

#: The policies each table shows, in its order (Table I's column blocks, the other tables' rows).
TABLE_POLICIES: dict[str, tuple[str, ...]] = {
    "lib_sparse": ("qcsa", "top1"),
    "icp_dependence": ("top1_gate_off", "top1", "qcsa_gate_off", "qcsa"),
    "same_budget": ("top1_score", "top1_fitness", "top1_run_balanced", "seqslam", "qcsa"),
    "qcs_ablation": ("llr_vanilla", "llr_hardneg", "llr_pair_quantile", "qcsa"),
    # Table VI: the descriptor-based policies (qcsa.transfer.evaluation), then MapClosures' (one run per evaluation,
    # no descriptor; qcsa.transfer.map_closures).
    "helipr_fixed": (
        "top1", "top1_same_acc", "llr_vanilla", "llr_hardneg", "qcsa", "map_closures", "map_closures_gicp",
    ),  # fmt: skip
    # The admission funnel's policies (qcsa.diagnostics.funnel): the per-family ones, then MapClosures' (one run each,
    # no descriptor).
    "admission_funnel": ("qcsa", "top1", "seqslam", "map_closures", "map_closures_gicp"),
    # The companion of Table I (qcsa.report.map_closures): QCSA and Top1+G-ICP aggregated over the families as in
    # Table I, then the MapClosures rows.
    "map_closures": ("qcsa", "top1", "map_closures", "map_closures_gicp"),
}

#: The QCSA entry its config-made variants share.
QCSA = "qcsa"
#: The rule family of the MapClosures policies, and the name their files carry in place of a descriptor family.
MAP_CLOSURES_RULE = "map_closures_factors"
MAP_CLOSURES_FAMILY = "map_closures"


def policy(name: str) -> Policy:
    """The catalogue entry of ``name``; a QCSA variant (``qcsa_delta0.2``, ``qcsa_h5-9``) gives the QCSA entry."""
    if name in CATALOGUE:
        return CATALOGUE[name]
    if name.startswith(("qcsa_delta", "qcsa_h")):
        return CATALOGUE[QCSA]
    raise KeyError(f"no policy {name!r} in the catalogue (qcsa.policies): one of {sorted(CATALOGUE)}")


def label(name: str, view: str = "") -> str:
    """The label of policy ``name`` in ``view`` (a table name; "" for the default label); an unknown name is
    printed as it is, as a user's own policy would be."""
    try:
        return policy(name).label_in(view)
    except KeyError:
        return name


def table_policies(table: str) -> list[str]:
    """The policies ``table`` shows, in its order."""
    return list(TABLE_POLICIES[table])


def policies_of_rule(factors_rule: str) -> list[str]:
    """The catalogue's policies whose factors ``factors_rule`` writes, in catalogue order."""
    return [entry.name for entry in _ENTRIES if entry.factors_rule == factors_rule]


def delta_variant(delta: float) -> str:
    """The name of QCSA at boundary delta ``delta`` (the main horizon, gate on): ``qcsa_delta0.2``."""
    return f"qcsa_delta{delta:g}"


def horizon_variant(horizon: str) -> str:
    """The name of QCSA's proposals and factors at horizon ``horizon`` ("h5-9", see :func:`horizon_name`)."""
    return f"qcsa_{horizon}"


def horizon_name(horizon: tuple[int, int] | list[int]) -> str:
    """Folder and policy suffix of a horizon [n_min, n_max]: "h5-11"."""
    return f"h{horizon[0]}-{horizon[1]}"
