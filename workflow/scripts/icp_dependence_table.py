"""Table II (LaTeX + CSV): admissions with the G-ICP gate off and on, aggregated over descriptors."""

from script_logging import log_to_rule_log

from qcsa.admission.evaluation import read_metrics
from qcsa.report.icp_dependence import AUDIT_ROWS, ICP_DEPENDENCE_COLUMNS, icp_dependence_rows
from qcsa.report.tables import write_table

log = log_to_rule_log(snakemake)
params = snakemake.params
paths = iter(snakemake.input.metrics)
# Inputs are expanded with the policy outermost, then the descriptor.
metrics = {policy: [read_metrics(next(paths)) for _ in params.descriptors] for policy in params.policies}
rows = icp_dependence_rows([AUDIT_ROWS[policy] for policy in params.policies], metrics)
log.info("\n%s", rows.to_string(index=False))
gate, labels = params.gate, params.labels
tolerance = f"{labels['loop_max_distance_m']:g}\\,m or {labels['loop_max_rotation_deg']:g}$^\\circ$"
write_table(
    rows,
    ICP_DEPENDENCE_COLUMNS,
    snakemake.output.tex,
    snakemake.output.csv,
    caption=(
        f"ICP-dependence audit, aggregated over {len(params.descriptors)} descriptors. The ``off'' rows insert "
        "every selected pair with its G-ICP measurement, ignoring the fitness/RMSE gate; the ``on'' rows use "
        f"the precision gate (fitness $\\geq$ {gate['fitness_min']:g}, "
        f"inlier RMSE $\\leq$ {gate['rmse_max_m']:g}\\,m). "
        "Adm., TP, FP: admitted motion-cluster pairs (repeated factors on one pair count once); Factors: "
        "inserted loop factors; W.meas.: reference-positive factors whose measurement is off the reference "
        f"relative pose by the reference-loop tolerance ({tolerance}) or more."
    ),
    label="tab:icp_dependence",
)
