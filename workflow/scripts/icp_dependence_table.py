"""Table II (LaTeX + CSV): admissions with the G-ICP gate off and on, aggregated over descriptors."""

from qcsa.config import DiagnosticsConfig, GateConfig, LabelsConfig, validate_subset
from qcsa.metrics.record import by_policy, read_metrics
from qcsa.report.icp_dependence import ICP_DEPENDENCE_COLUMNS, audit_row, icp_dependence_caption, icp_dependence_rows
from qcsa.report.tables import write_table

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
records = by_policy([read_metrics(path) for path in snakemake.input.metrics])
rows = icp_dependence_rows([audit_row(policy) for policy in params.policies], records)
log.info("\n%s", rows.to_string(index=False))
gate, labels = GateConfig.model_validate(params.gate), LabelsConfig.model_validate(params.labels)
write_table(
    rows,
    ICP_DEPENDENCE_COLUMNS,
    snakemake.output.tex,
    snakemake.output.csv,
    caption=icp_dependence_caption(
        len(params.descriptors), gate, labels, validate_subset(DiagnosticsConfig, params.diagnostics)
    ),
    label="tab:icp_dependence",
)
