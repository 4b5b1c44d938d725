"""Table II (``icp_dependence``): admissions with the G-ICP gate off and on, aggregated over descriptors.

Counts are summed over the descriptors' pooled metrics. ``adm`` is the number
of admitted motion-cluster pairs (TP + FP, repeated factors on one cluster
pair counted once, see :mod:`qcsa.metrics.counts`), so P = TP / Adm.; ``factors``
is the number of inserted loop factors (graph edges). ``wrong_meas`` counts
the reference-positive factors whose G-ICP measurement is off the reference
relative pose by the reference-loop tolerance or more, out of ``true_factors``
(see :mod:`qcsa.metrics.counts`); ``harmful`` the factors, true or false, whose
measurement is off by the harmful-factor thresholds (:mod:`qcsa.metrics.harm`).
"""

from __future__ import annotations

from dataclasses import dataclass

import pandas as pd

from qcsa.config import DiagnosticsConfig, GateConfig, LabelsConfig
from qcsa.metrics.record import MetricsRecord, aggregate
from qcsa.policies import policy
from qcsa.report.lib_sparse import harm_columns, harmful_note, loop_tolerance
from qcsa.report.tables import Column

ICP_DEPENDENCE_COLUMNS = [
    Column("method", "Method", "l"),
    Column("gate", "G-ICP gate", "l"),
    Column("adm", "Adm.", fmt="{:d}"),
    Column("tp", "TP", fmt="{:d}"),
    Column("fp", "FP", fmt="{:d}"),
    Column("P", "P", fmt="{:.3f}"),
    Column("factors", "Factors", fmt="{:d}"),
    Column("wrong_meas", "W.meas.", fmt="{:d}"),
    Column("harmful", "Harm.", fmt="{:d}"),
]


@dataclass(frozen=True)
class AuditRow:
    """One row of Table II: the method's name, the gate setting and the factor policy behind it."""

    method: str
    gate: str
    policy: str


def audit_row(name: str) -> AuditRow:
    """Table II's row of factor policy ``name``: its proposer and gate setting from the catalogue (qcsa.policies)."""
    entry = policy(name)
    return AuditRow(entry.method, "on" if entry.gate_on else "off", name)


def icp_dependence_rows(rows: list[AuditRow], records: dict[str, list[MetricsRecord]]) -> pd.DataFrame:
    """One table row per audit row, from the metrics records of every descriptor of its policy."""
    table = []
    for audit in rows:
        total = aggregate([record.pooled for record in records[audit.policy]])
        counts, check = total.counts, total.check
        table.append(
            {
                "method": audit.method,
                "gate": audit.gate,
                "policy": audit.policy,
                "adm": counts.accepted,
                "tp": counts.tp,
                "fp": counts.fp,
                "P": counts.precision,
                "factors": counts.n_factors,
                "true_factors": check.true_factors,
                "wrong_meas": check.wrong_measurements,
                "wrong_meas_share": check.wrong_share,
                **harm_columns(total),
            }
        )
    return pd.DataFrame(table)


def icp_dependence_caption(
    n_descriptors: int, gate: GateConfig, labels: LabelsConfig, diagnostics: DiagnosticsConfig
) -> str:
    """The LaTeX caption of Table II: what the gate-off and gate-on rows do and what each column counts."""
    return (
        f"ICP-dependence audit, aggregated over {n_descriptors} descriptors. The ``off'' rows insert "
        "every selected pair with its G-ICP measurement, ignoring the fitness/RMSE gate; the ``on'' rows use "
        f"the precision gate (fitness $\\geq$ {gate.fitness_min:g}, "
        f"inlier RMSE $\\leq$ {gate.rmse_max_m:g}\\,m). "
        "Adm., TP, FP: admitted motion-cluster pairs (repeated factors on one pair count once); Factors: "
        "inserted loop factors; W.meas.: reference-positive factors whose measurement is off the reference "
        f"relative pose by the reference-loop tolerance ({loop_tolerance(labels)}) or more. "
        + harmful_note(diagnostics)
    )
