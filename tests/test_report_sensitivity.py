"""Table III's LaTeX: parameter labels are LaTeX math, other text is escaped."""

import pandas as pd

from qcsa.report.sensitivity import SENSITIVITY_CSV_COLUMNS, sensitivity_latex


def test_parameter_labels_are_math_and_named_once_per_block():
    values = {"edges": 10, "P": 0.5, "R": 0.1, "FA_1k": 1.0, "gicp_q": 0.4, "ate_mean": 0.2, "ate_max": 0.3}
    rows = pd.DataFrame(
        [
            {"param": "delta", "value": "0.20", "policy": "qcsa_delta0.2", **values, "tp": 5, "fp": 5},
            {"param": "delta", "value": "0.30", "policy": "qcsa", **values, "tp": 5, "fp": 5},
            {"param": "horizon", "value": "[5,7]", "policy": "qcsa_h5-7", **values, "tp": 5, "fp": 5},
        ],
        columns=list(SENSITIVITY_CSV_COLUMNS),
    )
    tex = sensitivity_latex(rows, "caption")
    assert "\n$\\delta$ & 0.20 & 10" in tex and "\n & 0.30 & 10" in tex and "\n$h$ & [5,7]" in tex
    assert "textbackslash" not in tex
