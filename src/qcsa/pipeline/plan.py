"""The experiment plan: which policies, horizons and table rows one configuration runs.

:func:`experiment_plan` turns the validated config (the dict ``validate_config(...).model_dump()`` gives) into an
:class:`ExperimentPlan`; the rule files read its fields, never a list of their own. Policy names, labels and the
tables' policy lists come from the catalogue (:mod:`qcsa.policies`); the config adds QCSA's sensitivity variants
(``sweeps``), the robust study's policies and back ends, and the transfer study's evaluations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

from qcsa.errors import QcsaError
from qcsa.policies import (
    CATALOGUE,
    MAP_CLOSURES_FAMILY,
    MAP_CLOSURES_RULE,
    QCSA,
    delta_variant,
    horizon_name,
    horizon_variant,
    policies_of_rule,
    policy,
    table_policies,
)
from qcsa.transfer.anchors import minimum_transfer_keyframes

#: The robust_backends keys each back end reads (qcsa.pgo.robust_backends): a parameter change reruns only its jobs.
ROBUST_BACKEND_KEYS: dict[str, tuple[str, ...]] = {
    "gaussian": (),
    "huber": ("huber_k",),
    "cauchy": ("cauchy_k",),
    "dcs": ("dcs_phi",),
    "gnc_tls": ("inlier_probability", "gnc_max_iterations"),
    "gnc_gm": ("inlier_probability", "gnc_max_iterations"),
    "pcm": ("inlier_probability",),
}


class PlanError(QcsaError, ValueError):
    """A configuration whose plan names something that does not exist (the message names the config key)."""


@dataclass(frozen=True)
class QcsaVariant:
    """One QCSA factor policy: boundary ``delta``, horizon name, gate on/off and the proposal table it reads."""

    delta: float
    horizon: str
    gate_on: bool
    proposals: str

    def as_params(self) -> dict[str, Any]:
        """The variant as the qcsa_factors job's ``variant`` param."""
        return {"delta": self.delta, "horizon": self.horizon, "gate_on": self.gate_on, "proposals": self.proposals}


class SensitivityRow(NamedTuple):
    """One row of Table III: the swept parameter, its value as printed and the policy run at it."""

    param: str
    value: str
    policy: str


@dataclass(frozen=True)
class TransferPlan:
    """Table VI's fixed transfer (``transfer:``); ``study`` False when ``transfer: null`` skips it."""

    study: bool
    #: None: the simulated bridge world (one sequence per transfer.routes key); a reader section: recordings.
    source: dict[str, Any] | None
    sequences: list[str]
    #: The evaluations [query, database] and their "<query>__<database>" names.
    pairs: list[list[str]]
    evaluations: list[str]
    #: Keyframes a transfer sequence needs for one full segment (qcsa.transfer.anchors.minimum_transfer_keyframes).
    min_keyframes: int


def transfer_plan(validated) -> TransferPlan:
    """Table VI's plan; PlanError for a simulated route too short for one transfer segment (a recorded sequence
    is checked in its import job, before anything is written)."""
    transfer = validated.transfer
    if transfer is None:
        return TransferPlan(False, None, [], [], [], 0)
    settings = validated.model_dump()["transfer"]
    minimum = minimum_transfer_keyframes(validated.qcsa.horizon[1], transfer.evaluation.segment_steps, transfer.anchors)
    spacing = transfer.anchors.trajectory_spacing_m
    for name, route in (settings["routes"] if transfer.source is None else {}).items():
        if route["length_m"] < (minimum - 1) * spacing:
            raise PlanError(
                f"config key 'transfer.routes.{name}.length_m': {route['length_m']:g} m, too short for one transfer "
                f"segment ({minimum} keyframes every {spacing:g} m = (qcsa.horizon[1] - 1) x the step of "
                "transfer.evaluation.segment_steps + 1)"
            )
    pairs = settings["pairs"]
    evaluations = [f"{query}__{database}" for query, database in pairs]
    return TransferPlan(True, settings["source"], transfer.sequence_names, pairs, evaluations, minimum)


@dataclass(frozen=True)
class ExperimentPlan:
    """Everything the rule files enumerate, built from one validated config by :func:`experiment_plan`."""

    #: Horizon name ("h5-11") -> [n_min, n_max] of the main horizon and every sweep horizon.
    horizons: dict[str, list[int]]
    main_horizon: str
    #: Horizon name -> its QCSA proposal policy ("qcsa" at the main horizon, "qcsa_h5-9" otherwise).
    qcsa_proposals: dict[str, str]
    #: The loosest configured delta (main or sweep): QCSA's proposals reach its boundary.
    loosest_delta: float
    #: QCSA factor policy -> its variant: the main point with the gate on and off, then the sweeps.
    qcsa_policies: dict[str, QcsaVariant]
    #: Swept delta -> its policy; swept horizon name -> its policy (the main value's is "qcsa").
    delta_sweep: dict[float, str]
    horizon_sweep: dict[str, str]
    #: Top1's factor policies -> whether the gate decides.
    top1_factor_policies: dict[str, bool]
    sparse_top1_policies: list[str]
    #: Policies whose proposal tables the gate registers.
    proposal_policies: list[str]
    #: Every policy that writes factors/<policy>/<descriptor>.parquet, one per descriptor family.
    factor_policies: list[str]
    #: MapClosures' policies (no descriptor: one factor file each, factors/<policy>/<map_closures_family>.parquet)
    #: -> whether the gate decides; the proposal table the gate registers for them (gate jobs of their own).
    map_closures_policies: dict[str, bool]
    map_closures_family: str
    map_closures_proposals: str
    #: The companion table of Table I (QCSA and Top1+G-ICP aggregated over the families, then MapClosures' rows).
    map_closures_table_policies: list[str]
    llr_stages: list[str]
    lib_sparse_policies: list[str]
    icp_dependence_policies: list[str]
    sensitivity_rows: list[SensitivityRow]
    same_budget_policies: list[str]
    #: The funnel's policies (its rows), split into the per-family ones and MapClosures'.
    funnel_policies: list[str]
    funnel_family_policies: list[str]
    funnel_map_closures_policies: list[str]
    #: The funnel's per-family policies that read their own proposal tables (QCSA's funnel re-derives its proposals).
    funnel_proposal_policies: list[str]
    #: The policies of Tables I and IV, in that order (the ATE attribution's).
    ate_attribution_policies: list[str]
    #: The robust study's policies (the table's rows), split into the per-family ones and MapClosures'.
    robust_policies: list[str]
    robust_family_policies: list[str]
    robust_map_closures_policies: list[str]
    robust_backends: list[str]
    #: The robust_backends keys the configured back ends read (a robust_backend job's params).
    robust_backend_settings: dict[str, Any]
    transfer: TransferPlan

    @property
    def sensitivity_policies(self) -> list[str]:
        """Table III's policies, one per row."""
        return [row.policy for row in self.sensitivity_rows]

    def proposal_horizon(self, proposals: str) -> str:
        """The horizon name of QCSA proposal policy ``proposals``."""
        return next(name for name, policy in self.qcsa_proposals.items() if policy == proposals)


def _qcsa_policies(delta: float, main: str, proposals: dict[str, str], delta_sweep: dict, horizon_sweep: dict):
    policies = {
        QCSA: QcsaVariant(delta, main, True, proposals[main]),
        f"{QCSA}_gate_off": QcsaVariant(delta, main, False, proposals[main]),
    }
    policies |= {name: QcsaVariant(d, main, True, proposals[main]) for d, name in delta_sweep.items() if name != QCSA}
    policies |= {name: QcsaVariant(delta, h, True, proposals[h]) for h, name in horizon_sweep.items() if name != QCSA}
    return policies


def _factor_policies(qcsa_policies: dict[str, QcsaVariant]) -> list[str]:
    """Every catalogue policy that writes factors, in catalogue order, QCSA's entries replaced by its variants."""
    names = []
    for entry in CATALOGUE.values():
        if entry.factors_rule == "qcsa_factors":
            names += [name for name in qcsa_policies if name not in names]
        elif entry.factors_rule not in (None, MAP_CLOSURES_RULE):
            names.append(entry.name)
    return names


def _proposal_policies(factor_policies: list[str], qcsa_proposals: dict[str, str]) -> list[str]:
    """The proposal tables the factor policies read, in catalogue order, QCSA's one per horizon."""
    tables = dict.fromkeys(policy(name).proposals for name in factor_policies if policy(name).proposals)
    return [name for table in tables for name in (qcsa_proposals.values() if table == QCSA else [table])]


def experiment_plan(validated) -> ExperimentPlan:
    """The plan of ``validated`` (what :func:`qcsa.config.validate_config` returns). Raises :class:`PlanError`
    for a robust-study policy that is not a factor policy of this plan or a transfer route too short."""
    config = validated.model_dump()
    qcsa, sweeps = config["qcsa"], config["sweeps"]
    main = horizon_name(qcsa["horizon"])
    horizons = {horizon_name(h): list(h) for h in [qcsa["horizon"], *sweeps["horizon"]]}
    proposals = {name: QCSA if name == main else horizon_variant(name) for name in horizons}
    delta_sweep = {d: QCSA if d == qcsa["delta"] else delta_variant(d) for d in sweeps["delta"]}
    horizon_sweep = {name: proposals[name] for name in map(horizon_name, sweeps["horizon"])}
    qcsa_policies = _qcsa_policies(qcsa["delta"], main, proposals, delta_sweep, horizon_sweep)
    top1 = {name: policy(name).gate_on for name in policies_of_rule("top1_factors")}
    sparse_top1 = policies_of_rule("sparse_top1_factors")
    factor_policies = _factor_policies(qcsa_policies)
    map_closures = {name: policy(name).gate_on for name in policies_of_rule(MAP_CLOSURES_RULE)}
    if MAP_CLOSURES_FAMILY in validated.run_descriptor_names():
        raise PlanError(
            f"config key 'descriptors': {MAP_CLOSURES_FAMILY!r} names the MapClosures policies' files in place of "
            "a descriptor family (qcsa.policies.MAP_CLOSURES_FAMILY): rename the family"
        )
    sensitivity_rows = [SensitivityRow("delta", f"{d:.2f}", name) for d, name in delta_sweep.items()] + [
        SensitivityRow("horizon", f"[{name[1:].replace('-', ',')}]", name_policy)
        for name, name_policy in horizon_sweep.items()
    ]
    robust = config["robust_backends"]
    for name in robust["policies"]:
        if name not in factor_policies and name not in map_closures:
            raise PlanError(
                f"config key 'robust_backends.policies': no factor policy {name!r} "
                f"(one of {factor_policies + list(map_closures)})"
            )
    read_keys = sorted({key for backend in robust["backends"] for key in ROBUST_BACKEND_KEYS[backend]})
    funnel = table_policies("admission_funnel")
    return ExperimentPlan(
        horizons=horizons,
        main_horizon=main,
        qcsa_proposals=proposals,
        loosest_delta=max([qcsa["delta"], *sweeps["delta"]]),
        qcsa_policies=qcsa_policies,
        delta_sweep=delta_sweep,
        horizon_sweep=horizon_sweep,
        top1_factor_policies=top1,
        sparse_top1_policies=sparse_top1,
        proposal_policies=_proposal_policies(factor_policies, proposals),
        factor_policies=factor_policies,
        map_closures_policies=map_closures,
        map_closures_family=MAP_CLOSURES_FAMILY,
        map_closures_proposals=next(p for p in map(policy, map_closures) if p.proposals).proposals,
        map_closures_table_policies=table_policies("map_closures"),
        llr_stages=[name for name in table_policies("qcs_ablation") if policy(name).factors_rule is None],
        lib_sparse_policies=table_policies("lib_sparse"),
        icp_dependence_policies=table_policies("icp_dependence"),
        sensitivity_rows=sensitivity_rows,
        same_budget_policies=table_policies("same_budget"),
        funnel_policies=funnel,
        funnel_family_policies=[name for name in funnel if name not in map_closures],
        funnel_map_closures_policies=[name for name in funnel if name in map_closures],
        funnel_proposal_policies=[name for name in funnel if name != QCSA and name not in map_closures],
        ate_attribution_policies=list(dict.fromkeys([*table_policies("lib_sparse"), *table_policies("same_budget")])),
        robust_policies=list(robust["policies"]),
        robust_family_policies=[name for name in robust["policies"] if name not in map_closures],
        robust_map_closures_policies=[name for name in robust["policies"] if name in map_closures],
        robust_backends=list(robust["backends"]),
        robust_backend_settings={key: robust[key] for key in read_keys},
        transfer=transfer_plan(validated),
    )
