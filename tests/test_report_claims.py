"""The claims table: every claim holds on tables holding the paper's numbers, fails when one number is flipped."""

import numpy as np
import pandas as pd
import pytest

from qcsa.report.claims import (
    CLAIMS,
    CLAIMS_CSV_COLUMNS,
    FINDINGS,
    NOT_BUILT,
    TABLE_SOURCES,
    TIMED_CLAIMS,
    Claim,
    claim_rows,
    claims_caption,
    claims_latex,
    grouped_by_table,
    map_closures_findings,
    robust_backend_findings,
    write_claims,
)

NAN = float("nan")


def paper_tables() -> dict[str, pd.DataFrame]:
    """The paper's Tables I-VI and runtime numbers in the columns of this pipeline's CSVs."""
    lib_sparse = pd.DataFrame(
        [
            # A per-descriptor row that must not be read as the aggregate.
            ("lidar_iris", "qcsa", 64, 0.688, 16.1, 0.506, 0.229, 0.695),
            ("Aggregate", "qcsa", 492, 0.717, 16.0, 0.476, 0.224, 0.778),
            ("lidar_iris", "top1", 304, 0.576, 103.9, 1.0, 0.176, 0.512),
            ("Aggregate", "top1", 1853, 0.542, 97.7, 1.0, 0.229, 1.064),
            ("Aggregate", "odometry", 0, NAN, NAN, NAN, 0.582, 2.175),
        ],
        columns=["descriptor", "policy", "edges", "P", "FA_1k", "gicp_q", "ate_mean", "ate_max"],
    )
    icp_dependence = pd.DataFrame(
        [
            ("Top1", "off", "top1_gate_off", 7777, 1073, 6704, 0.138),
            ("Top1", "on", "top1", 1853, 1004, 849, 0.542),
            ("QCSA", "off", "qcsa_gate_off", 984, 356, 628, 0.362),
            ("QCSA", "on", "qcsa", 492, 353, 139, 0.717),
        ],
        columns=["method", "gate", "policy", "adm", "tp", "fp", "P"],
    )
    # Read back from CSV the value column is text ("0.20", "[5,7]"); rows deliberately out of order.
    qcs_sensitivity = pd.DataFrame(
        [
            ("delta", "0.25", 485, 15.7, 0.429),
            ("delta", "0.20", 448, 14.3, 0.378),
            ("delta", "0.30", 492, 16.0, 0.476),
            ("delta", "0.35", 502, 16.8, 0.520),
            ("delta", "0.40", 512, 17.2, 0.567),
            ("horizon", "[5,11]", 492, 16.0, 0.476),
            ("horizon", "[5,7]", 626, 24.7, 0.482),
            ("horizon", "[5,9]", 550, 20.3, 0.478),
        ],
        columns=["param", "value", "edges", "FA_1k", "gicp_q"],
    )
    same_budget = pd.DataFrame(
        [
            ("Odometry only", "odometry", NAN, NAN, 0.582, 2.175, 0),
            ("Top1+G-ICP score", "top1_score", 0.457, 34.3, 0.575, 2.487, 492),
            ("Top1+G-ICP fitness", "top1_fitness", 0.770, 14.5, 0.605, 3.018, 492),
            ("Top1+G-ICP run-balanced", "top1_run_balanced", 0.591, 25.8, 0.587, 2.783, 492),
            ("SeqSLAM", "seqslam", 0.445, 34.6, 0.272, 0.895, 492),
            ("QCSA", "qcsa", 0.717, 16.0, 0.224, 0.778, 492),
        ],
        columns=["method", "policy", "P", "FA_1k", "ate_mean", "ate_max", "factors"],
    )
    qcs_ablation = pd.DataFrame(
        [
            (1, "llr_vanilla", 5927, 0.180, 0.682, 559.5),
            (2, "llr_hardneg", 520, 0.385, 0.060, 36.8),
            (3, "llr_pair_quantile", 1911, 0.573, 0.220, 93.9),
            (4, "qcsa", 492, 0.717, 0.057, 16.0),
        ],
        columns=["stage", "policy", "acc", "pair_P", "acc_q", "FA_1k"],
    )
    helipr_fixed = pd.DataFrame(
        [
            ("top1", 1701, 305, 0.821, 179.3, 0.104),
            ("top1_same_acc", 1037, 140, 0.865, 82.3, 0.030),
            ("llr_vanilla", 3203, 1227, 0.617, 721.3, 0.238),
            ("llr_hardneg", 1636, 491, 0.700, 288.7, 0.046),
            ("qcsa", 1037, 108, 0.896, 63.5, 0.029),
        ],
        columns=["policy", "acc", "fp", "P", "FA_1k", "hn_acc"],
    ).assign(descriptor="Aggregate")
    runtime = pd.DataFrame(
        [("Aggregate", "top1", 1.0, 224.2), ("Aggregate", "qcsa", 0.723, 164.6)],
        columns=["descriptor", "policy", "gicp_q", "verifier_ms_q"],
    )
    return {
        "lib_sparse": lib_sparse,
        "icp_dependence": icp_dependence,
        "qcs_sensitivity": qcs_sensitivity,
        "same_budget": same_budget,
        "qcs_ablation": qcs_ablation,
        "helipr_fixed": helipr_fixed,
        "runtime": runtime,
    }


def claim_index(table: str, start: str) -> int:
    """The position in CLAIMS of the one claim of ``table`` whose text starts with ``start``."""
    found = [i for i, c in enumerate(CLAIMS) if c.table == table and c.text.startswith(start)]
    assert len(found) == 1, (table, start, found)
    return found[0]


def set_value(tables, source, match: dict, column, value):
    frame = tables[source]
    mask = np.logical_and.reduce([frame[k] == v for k, v in match.items()])
    assert mask.sum() == 1
    frame.loc[mask, column] = value


def test_every_claim_holds_on_the_paper_numbers_and_reproduces_its_paper_text():
    rows = claim_rows(paper_tables())
    assert list(rows.columns) == list(CLAIMS_CSV_COLUMNS)
    assert len(rows) == len(CLAIMS)
    assert (rows["holds"] == "yes").all(), rows[rows["holds"] != "yes"]
    # The paper column is the paper's numbers put through the same formatter as ours.
    assert (rows["ours"] == rows["paper"]).all(), rows[rows["ours"] != rows["paper"]][["paper", "ours"]]


def test_every_paper_table_has_claims_and_a_source():
    claims = CLAIMS + FINDINGS + robust_backend_findings() + map_closures_findings()
    assert {c.table for c in claims} == set(TABLE_SOURCES)


def map_closures_tables() -> dict[str, pd.DataFrame]:
    """Hand-made MapClosures table and robust rows: QCSA over 7 families, MapClosures one run (5 sequences)."""
    table = pd.DataFrame(
        [
            ("qcsa", 7, 0.950, 0.632, 14, 2.0),
            ("top1", 7, 0.863, 0.587, 0, 0.0),
            ("map_closures", 1, 0.400, 1.800, 6, 6.0),
            ("map_closures_gicp", 1, 1.000, 0.900, 0, 0.0),
            ("odometry", NAN, NAN, 2.092, NAN, NAN),
        ],
        columns=["policy", "families", "P", "ate_max", "harmful", "harmful_per_family"],
    ).assign(descriptor="Aggregate")
    robust = pd.DataFrame(
        # policy, backend, graphs, kept, true_kept, harmful_factors, harmful_rejected, ate_max
        [
            ("qcsa", "gaussian", 35, 764, 726, 14, 0, 0.632),
            ("qcsa", "gnc_tls", 35, 760, 726, 14, 10, 0.600),
            ("map_closures", "gaussian", 5, 10, 4, 6, 0, 1.800),
            ("map_closures", "gnc_tls", 5, 6, 4, 6, 4, 1.100),
        ],
        columns=["policy", "backend", "graphs", "kept", "true_kept", "harmful_factors", "harmful_rejected", "ate_max"],
    )
    return {"map_closures": table, "robust_backends": robust}


def test_findings_against_map_closures_with_and_without_a_robust_back_end():
    tables = map_closures_tables()
    rows = claim_rows(tables, map_closures_findings())
    assert rows["table"].tolist() == ["MapClosures"] * 4 + ["robust"] * 4
    assert (rows["paper"] == "not reported").all()
    assert rows["holds"].tolist() == ["yes"] * 3 + ["yes"] + ["yes"] * 4, rows
    assert rows["ours"].tolist() == [
        "0.632 vs 1.800 m", "0.632 vs 0.900 m", "0.950 vs 0.400", "2.0 vs 6.0",
        "0.600 vs 1.100 m", "0.632 vs 1.100 m",
        f"{726 / 760:.3f} vs {4 / 6:.3f}",  # true kept / kept under GNC-TLS
        f"{4 / 35:.2f} vs {2 / 5:.2f}",  # harmful kept per graph: (14 - 10) / 35 vs (6 - 4) / 5
    ]  # fmt: skip
    # Flip each: MapClosures better than QCSA.
    set_value(tables, "map_closures", {"policy": "map_closures"}, "ate_max", 0.5)
    set_value(tables, "map_closures", {"policy": "map_closures_gicp"}, "ate_max", 0.6)
    set_value(tables, "map_closures", {"policy": "map_closures"}, "P", 0.99)
    set_value(tables, "map_closures", {"policy": "map_closures"}, "harmful_per_family", 1.0)
    set_value(tables, "robust_backends", {"policy": "map_closures", "backend": "gnc_tls"}, "ate_max", 0.55)
    set_value(tables, "robust_backends", {"policy": "map_closures", "backend": "gnc_tls"}, "true_kept", 6)
    set_value(tables, "robust_backends", {"policy": "map_closures", "backend": "gnc_tls"}, "harmful_rejected", 6)
    assert claim_rows(tables, map_closures_findings())["holds"].tolist() == ["no"] * 8
    # Without MapClosures' rows (a config without them in robust_backends.policies) or its table: n.a.
    tables["robust_backends"] = tables["robust_backends"][tables["robust_backends"]["policy"] == "qcsa"]
    del tables["map_closures"]
    rows = claim_rows(tables, map_closures_findings())
    assert rows["holds"].tolist() == ["n.a."] * 8
    assert rows["ours"][0] == NOT_BUILT and rows["ours"][4].startswith("no row with policy = map_closures")


def validity_frame(pooled: list[tuple[float, float, float, float]], folds: list[tuple[float, float, float]]):
    """calibration_validity rows: pooled (delta, empirical, band_low, band_high) and per-fold rows."""
    rows = [("pooled", "pooled", *values) for values in pooled]
    rows += [("d1", f"lib{i:02d}", 0.3, *values) for i, values in enumerate(folds)]
    return pd.DataFrame(rows, columns=["descriptor", "fold", "delta", "empirical", "band_low", "band_high"])


def test_findings_harmful_factors_and_calibration_validity():
    tables = paper_tables()
    tables["lib_sparse"]["harmful"] = [1, 17, 0, 8, NAN]  # QCSA aggregate 17, Top1 aggregate 8
    inside = [(0.2, 0.198, 0.171, 0.230), (0.3, 0.286, 0.267, 0.333)]
    tables["calibration_validity"] = validity_frame(inside, [(0.29, 0.2, 0.4)] * 9 + [(0.05, 0.2, 0.4)])
    rows = claim_rows(tables, FINDINGS)
    assert rows["holds"].tolist() == ["no", "yes", "yes"]
    assert rows["ours"][0] == "17 vs 8"
    assert rows["ours"][1] == "0.2: 0.198 [0.171, 0.230], 0.3: 0.286 [0.267, 0.333]"
    assert rows["ours"][2].startswith("90% of 10 inside")
    tables["lib_sparse"]["harmful"] = [1, 8, 0, 8, NAN]  # a tie is "no more"
    outside = [(0.2, 0.198, 0.171, 0.230), (0.3, 0.340, 0.267, 0.333)]  # one delta above its band
    tables["calibration_validity"] = validity_frame(outside, [(0.29, 0.2, 0.4)] * 8 + [(0.05, 0.2, 0.4)] * 2)
    assert claim_rows(tables, FINDINGS)["holds"].tolist() == ["yes", "no", "no"]
    del tables["calibration_validity"]
    assert claim_rows(tables, FINDINGS)["holds"].tolist() == ["yes", "n.a.", "n.a."]


# (table, claim text start, source CSV, row match, column, value that breaks the claim)
FLIPS = [
    ("I", "QCSA inserts at most half", "lib_sparse", {"descriptor": "Aggregate", "policy": "qcsa"}, "edges", 927),
    ("I", "QCSA's aggregate P", "lib_sparse", {"descriptor": "Aggregate", "policy": "qcsa"}, "P", 0.5),
    ("I", "QCSA's aggregate FA/1k", "lib_sparse", {"descriptor": "Aggregate", "policy": "qcsa"}, "FA_1k", 98.0),
    ("I", "QCSA runs G-ICP", "lib_sparse", {"descriptor": "Aggregate", "policy": "qcsa"}, "gicp_q", 1.0),
    ("I", "QCSA's mean ATE is at most", "lib_sparse", {"descriptor": "Aggregate", "policy": "qcsa"}, "ate_mean", 0.26),
    ("I", "QCSA's worst-sequence ATE is below Top1", "lib_sparse", {"descriptor": "Aggregate", "policy": "top1"},
     "ate_max", 0.7),
    ("I", "QCSA's mean ATE is below odometry", "lib_sparse", {"policy": "odometry"}, "ate_mean", 0.2),
    ("I", "QCSA's worst-sequence ATE is below odometry", "lib_sparse", {"policy": "odometry"}, "ate_max", 0.7),
    ("II", "Top1: the G-ICP gate", "icp_dependence", {"policy": "top1"}, "fp", 3352),
    ("II", "QCSA: the G-ICP gate", "icp_dependence", {"policy": "qcsa"}, "fp", 400),
    ("II", "With the gate off, QCSA's FP", "icp_dependence", {"policy": "qcsa_gate_off"}, "fp", 3353),
    ("II", "With the gate off, QCSA's P", "icp_dependence", {"policy": "top1_gate_off"}, "P", 0.4),
    ("III", "Factors are non-decreasing", "qcs_sensitivity", {"param": "delta", "value": "0.35"}, "edges", 491),
    ("III", "FA/1k is non-decreasing", "qcs_sensitivity", {"param": "delta", "value": "0.20"}, "FA_1k", 15.8),
    ("III", "G-ICP/q is non-decreasing", "qcs_sensitivity", {"param": "delta", "value": "0.40"}, "gicp_q", 0.5),
    ("III", "A shorter horizon admits more factors", "qcs_sensitivity", {"param": "horizon", "value": "[5,9]"},
     "edges", 492),
    ("III", "A shorter horizon admits more false", "qcs_sensitivity", {"param": "horizon", "value": "[5,7]"},
     "FA_1k", 20.0),
    ("IV", "Every sparse row", "same_budget", {"policy": "seqslam"}, "factors", 400),
    ("IV", "At the equal budget QCSA has the lowest mean", "same_budget", {"policy": "seqslam"}, "ate_mean", 0.2),
    ("IV", "At the equal budget QCSA has the lowest worst", "same_budget", {"policy": "top1_score"}, "ate_max", 0.7),
    ("IV", "SeqSLAM's mean and worst", "same_budget", {"policy": "top1_run_balanced"}, "ate_max", 0.85),
    ("IV", "Fitness ranking has the highest P", "same_budget", {"policy": "top1_score"}, "P", 0.8),
    ("IV", "Fitness ranking has the lowest FA/1k", "same_budget", {"policy": "top1_fitness"}, "FA_1k", 26.0),
    ("V", "Stage 2 (HN null) raises", "qcs_ablation", {"stage": 2}, "pair_P", 0.1),
    ("V", "Stage 2 lowers FA/1k", "qcs_ablation", {"stage": 1}, "FA_1k", 30.0),
    ("V", "Stage 2 admits fewer", "qcs_ablation", {"stage": 1}, "acc", 500),
    ("V", "Stage 3 (pair quantile)", "qcs_ablation", {"stage": 3}, "acc", 500),
    ("V", "Stage 4 (QCSA) has the highest", "qcs_ablation", {"stage": 3}, "pair_P", 0.8),
    ("V", "Stage 4 has the lowest Acc./q", "qcs_ablation", {"stage": 4}, "acc_q", 0.061),
    ("V", "Stage 4 has the lowest FA/1k", "qcs_ablation", {"stage": 2}, "FA_1k", 15.0),
    ("VI", "QCSA's P is above", "helipr_fixed", {"policy": "top1_same_acc"}, "acc", 1000),
    ("VI", "QCSA's FA/1k", "helipr_fixed", {"policy": "qcsa"}, "FA_1k", 90.0),
    ("VI", "QCSA accepts fewer", "helipr_fixed", {"policy": "llr_hardneg"}, "fp", 100),
    ("VI", "QCSA's HN-acc", "helipr_fixed", {"policy": "qcsa"}, "hn_acc", 0.05),
    ("runtime", "QCSA's expected", "runtime", {"descriptor": "Aggregate", "policy": "qcsa"}, "verifier_ms_q", 230.0),
    ("runtime", "On the aliasing-heavy", "runtime", {"descriptor": "Aggregate", "policy": "qcsa"}, "gicp_q", 1.2),
]


def test_grouping_puts_each_tables_claims_in_one_block_in_first_seen_order():
    claims = tuple(Claim(table, f"c{i}", "", None) for i, table in enumerate(["I", "II", "VI", "I", "III-D", "II"]))
    grouped = grouped_by_table(claims)
    assert [(c.table, c.text) for c in grouped] == [
        ("I", "c0"), ("I", "c3"), ("II", "c1"), ("II", "c5"), ("VI", "c2"), ("III-D", "c4"),
    ]  # fmt: skip


def test_every_claim_has_a_flip():
    assert sorted(claim_index(table, start) for table, start, *_ in FLIPS) == list(range(len(CLAIMS)))


# Flips whose number also enters other claims: those claims fail with it.
ALSO_FAILING = {
    ("IV", "At the equal budget QCSA has the lowest worst"): [("IV", "SeqSLAM's mean and worst")],
}


@pytest.mark.parametrize("table, start, source, match, column, value", FLIPS)
def test_a_flipped_number_fails_exactly_its_claim(table, start, source, match, column, value):
    tables = paper_tables()
    set_value(tables, source, match, column, value)
    holds = claim_rows(tables)["holds"]
    expected = {claim_index(table, start), *(claim_index(*c) for c in ALSO_FAILING.get((table, start), []))}
    assert set(np.flatnonzero(holds == "no")) == expected
    assert (holds.drop(list(expected)) == "yes").all()


def test_boundaries_of_the_thresholds():
    tables = paper_tables()
    index = claim_index("I", "QCSA inserts at most half")
    set_value(tables, "lib_sparse", {"descriptor": "Aggregate", "policy": "top1"}, "edges", 984)
    assert claim_rows(tables)["holds"][index] == "yes"  # exactly half is "at most half"
    set_value(tables, "lib_sparse", {"descriptor": "Aggregate", "policy": "qcsa"}, "ate_mean", 1.1 * 0.229)
    assert claim_rows(tables)["holds"][claim_index("I", "QCSA's mean ATE is at most")] == "yes"
    set_value(tables, "qcs_sensitivity", {"param": "delta", "value": "0.35"}, "edges", 492)
    assert claim_rows(tables)["holds"][claim_index("III", "Factors are non-decreasing")] == "yes"  # a tie
    set_value(tables, "qcs_sensitivity", {"param": "horizon", "value": "[5,9]"}, "edges", 626)
    assert claim_rows(tables)["holds"][claim_index("III", "A shorter horizon admits more factors")] == "no"
    set_value(tables, "icp_dependence", {"policy": "qcsa"}, "fp", 314)  # 50 % removed is not "most"
    assert claim_rows(tables)["holds"][claim_index("II", "QCSA: the G-ICP gate")] == "no"


def test_nan_values_missing_rows_and_missing_tables_give_na():
    tables = paper_tables()
    set_value(tables, "lib_sparse", {"descriptor": "Aggregate", "policy": "qcsa"}, "P", NAN)
    set_value(tables, "qcs_ablation", {"stage": 3}, "pair_P", NAN)  # a competitor's value
    tables["same_budget"] = tables["same_budget"][tables["same_budget"]["policy"] != "seqslam"]
    tables["qcs_sensitivity"] = tables["qcs_sensitivity"][tables["qcs_sensitivity"]["param"] == "horizon"]
    del tables["helipr_fixed"], tables["runtime"]
    rows = claim_rows(tables)
    holds = rows["holds"]
    assert holds[claim_index("I", "QCSA's aggregate P")] == "n.a."
    assert holds[claim_index("I", "QCSA's aggregate FA/1k")] == "yes"
    assert holds[claim_index("V", "Stage 4 (QCSA) has the highest")] == "n.a."
    seqslam = claim_index("IV", "SeqSLAM's mean and worst")
    assert holds[seqslam] == "n.a." and "no row with policy = seqslam" in rows["ours"][seqslam]
    assert holds[claim_index("IV", "At the equal budget QCSA has the lowest mean")] == "yes"
    assert holds[claim_index("III", "Factors are non-decreasing")] == "n.a."
    assert holds[claim_index("III", "A shorter horizon admits more factors")] == "yes"
    absent = rows["table"].isin(["VI", "runtime"])
    assert absent.sum() == 6 and (rows.loc[absent, "holds"] == "n.a.").all()
    assert (rows.loc[absent, "ours"] == NOT_BUILT).all()
    # n.a. among the built tables: the two NaN claims, the SeqSLAM claim and the three delta claims, nothing else.
    assert (holds[~absent] == "n.a.").sum() == 6


def test_latex_has_one_row_per_claim_and_escapes(tmp_path):
    rows = claim_rows({"lib_sparse": paper_tables()["lib_sparse"]})
    caption = claims_caption("library_sim", 0.3, [5, 11], ["a", "b", "c"], ["lib01", "lib_02"])
    tex = claims_latex(rows, caption)
    body = tex[tex.index(r"Table & Claim") : tex.index(r"\bottomrule")].splitlines()
    claim_lines = [line for line in body[1:] if line.endswith(r"\\")]
    assert len(claim_lines) == len(CLAIMS)
    assert r"dataset library\_sim, 3 descriptor families, sequences lib01, lib\_02" in tex
    assert r"$\delta=0.3$, horizon $[5, 11]$" in tex
    assert r"at most 10\% above" in tex and r"(-2\%)" in tex and "10% " not in tex
    # The table id is named once per block of its claims, blocks separated by a midrule.
    assert sum(line.startswith("I & ") for line in claim_lines) == 1
    assert tex.count(r"\midrule") == len({c.table for c in CLAIMS})
    write_claims(rows, tmp_path / "claims.tex", tmp_path / "tables" / "claims.csv", caption)
    back = pd.read_csv(tmp_path / "tables" / "claims.csv", keep_default_na=False)
    assert list(back.columns) == list(CLAIMS_CSV_COLUMNS)
    assert back.equals(rows)


def test_a_timed_claim_prints_its_numbers_in_the_csv_only(tmp_path):
    rows = claim_rows(paper_tables())
    timed = rows["claim"].isin(TIMED_CLAIMS)
    assert timed.sum() == 1 and rows.loc[timed, "ours"].iloc[0] == "164.6 vs 224.2 ms/q"
    tex = claims_latex(rows, "caption")
    assert "vs 224.2 ms/q & yes" not in tex and "ms/q & timed: see runtime.tex & timed" in tex
    assert "0.723 & yes" in tex  # the G-ICP/q claim of the same block is a count, printed as always
    write_claims(rows, tmp_path / "claims.tex", tmp_path / "claims.csv", "caption")
    assert pd.read_csv(tmp_path / "claims.csv", keep_default_na=False).loc[timed.to_numpy(), "ours"].iloc[0] == (
        "164.6 vs 224.2 ms/q"
    )
