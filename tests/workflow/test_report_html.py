"""The HTML report of a finished run (snakemake --report) holds every figure and every table CSV of that run."""

import json
import re

import pytest

from tests.workflow.conftest import run_snakemake

pytestmark = pytest.mark.workflow


def report_results(html: str) -> dict[str, dict]:
    """The report's result records, keyed by their path in the working directory (from the embedded JSON)."""
    records = {}
    pattern = r'"(results/[^"]+)": (\{"name": )'
    decoder = json.JSONDecoder()
    for match in re.finditer(pattern, html):
        record, _ = decoder.raw_decode(html, match.start(2))
        records[match.group(1)] = record
    return records


def test_report_holds_every_figure_and_table_of_the_run(finished_workflow, tmp_path):
    report = tmp_path / "report.html"
    result = run_snakemake(finished_workflow, "--report", str(report), "all")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    results = finished_workflow / "results" / "library_test"
    produced = sorted(
        str(path.relative_to(finished_workflow))
        for path in [*results.glob("figures/**/*.png"), *results.glob("tables/*.csv")]
    )
    assert len(produced) > 20  # the run's figures and tables, not an empty folder
    records = report_results(report.read_text())
    assert sorted(records) == produced
    for path, record in records.items():
        assert record["caption"].strip(), path  # every entry carries its caption
        assert record["labels"], path
    assert "Query-Calibrated Segmental Admission" in report.read_text()  # report/workflow.rst
