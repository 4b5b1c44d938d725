"""End to end: the whole DAG on config/test.yaml in a temporary working directory."""

import numpy as np
import pandas as pd
import pytest

from tests.workflow.conftest import copy_workdir, run_snakemake

pytestmark = pytest.mark.workflow


def snakemake(workdir, *args):
    return run_snakemake(workdir, *args)


@pytest.fixture(scope="module")
def finished_run(finished_workflow):
    return finished_workflow


def test_all_produces_the_dataset_table_and_figures(finished_run):
    table = pd.read_csv(finished_run / "results" / "library_test" / "tables" / "dataset.csv")
    assert list(table["seq"][:2]) == ["t01", "t02"]
    assert (table["keyframes"][:2] > 50).all()
    tex = (finished_run / "results" / "library_test" / "paper_tables" / "dataset.tex").read_text()
    assert r"\toprule" in tex and "t01" in tex
    figures = finished_run / "results" / "library_test" / "figures"
    assert (figures / "reference_trajectories.png").stat().st_size > 10_000
    assert (figures / "world_top_view.png").stat().st_size > 10_000
    assert (finished_run / "logs" / "library_test" / "simulate_sequence" / "t01.log").is_file()


def test_second_run_has_nothing_to_do(finished_run):
    result = snakemake(finished_run, "-n", "all")
    assert result.returncode == 0
    assert "Nothing to be done" in result.stdout + result.stderr


def planned_jobs(output):
    """Rule name -> count from the "Job stats" block of a dry run."""
    lines = output.split("Job stats:")[1].splitlines()[3:]
    jobs = {}
    for line in lines:
        parts = line.split()
        if len(parts) != 2 or parts[0] == "total":
            break
        jobs[parts[0]] = int(parts[1])
    return jobs


def test_delta_override_reruns_only_admission_and_below(finished_run):
    # 0.25 is a sweep value: its pairs are already registered, so nothing upstream of admission reruns.
    result = snakemake(finished_run, "-n", "all", "--config", "qcsa={delta: 0.25}")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    jobs = planned_jobs(result.stdout)
    assert jobs["qcsa_factors"] > 0 and jobs["pgo"] > 0 and "qcs_sensitivity_table" in jobs
    upstream = {"simulate_sequence", "extract_descriptors", "score_matrix", "reference_labels", "calibration"}
    assert not upstream & set(jobs), jobs
    assert not {"gate", "qcsa_proposals", "top1_proposals"} & set(jobs), jobs


def test_qcsa_tables_are_written(finished_run):
    tables = finished_run / "results" / "library_test" / "tables"
    lib_sparse = pd.read_csv(tables / "lib_sparse.csv")
    assert {"qcsa", "top1", "odometry"} <= set(lib_sparse["policy"])
    aggregate = lib_sparse[(lib_sparse["descriptor"] == "Aggregate") & (lib_sparse["policy"] == "qcsa")].iloc[0]
    assert 0.0 <= aggregate["gicp_q"] <= 3.0  # at most three representatives per query
    sensitivity = pd.read_csv(tables / "qcs_sensitivity.csv")
    assert list(sensitivity["param"]) == ["delta"] * 2 + ["horizon"] * 2  # config/test.yaml's sweeps
    assert (sensitivity["tp"] + sensitivity["fp"] <= sensitivity["edges"]).all()
    ablation = pd.read_csv(tables / "qcs_ablation.csv")
    assert list(ablation["stage"]) == [1, 2, 3, 4]
    assert (ablation["acc"] == ablation["tp"] + ablation["fp"]).all()
    for name in ("qcs_sensitivity.tex", "qcs_ablation.tex", "lib_sparse.tex", "icp_dependence.tex"):
        assert r"\toprule" in (finished_run / "results" / "library_test" / "paper_tables" / name).read_text()
    assert (finished_run / "results" / "library_test" / "figures" / "delta_sweep.png").is_file()
    retrieval = pd.read_csv(tables / "retrieval.csv", keep_default_na=False).set_index(["descriptor", "seq"])
    # Every row names its checkpoint: the test config trains the learned families here (2 steps), none else has one.
    assert retrieval.loc["minkloc3d_v2", "weights"].str.startswith("trained on tt01").all()
    assert (retrieval.loc["scan_context_pp", "weights"] == "").all()


def test_table_vi_and_the_robust_back_ends_are_written(finished_run):
    tables = finished_run / "results" / "library_test" / "tables"
    transfer = pd.read_csv(tables / "helipr_fixed.csv")
    aggregate = transfer[transfer["descriptor"] == "Aggregate"].set_index("policy")
    assert list(aggregate.index) == [
        "top1", "top1_same_acc", "llr_vanilla", "llr_hardneg", "qcsa", "map_closures", "map_closures_gicp",
    ]  # fmt: skip
    # MapClosures (one run per evaluation, no family): every query anchor is a query group, as in each family.
    per_family = transfer.loc[~transfer["descriptor"].isin(["Aggregate", "map_closures"]), "descriptor"].nunique()
    assert aggregate.loc["map_closures", "query_groups"] * per_family == aggregate.loc["top1", "query_groups"]
    # Top1 accepts every query group; Top1@same-Acc keeps QCSA's count; accepted = TP + FP everywhere.
    assert aggregate.loc["top1", "acc"] > 0
    assert aggregate.loc["top1_same_acc", "acc"] == aggregate.loc["qcsa", "acc"]
    assert (transfer["acc"] == transfer["tp"] + transfer["fp"]).all()
    assert set(transfer["evaluation"]) == {"bridge01__bridge02", "all"}  # config/test.yaml's one pair
    retrieval = pd.read_csv(tables / "transfer_retrieval.csv")
    families = transfer.loc[~transfer["descriptor"].isin(["Aggregate", "map_closures"]), "descriptor"].nunique()
    assert len(retrieval) == 2 * families  # each family on the one pair and over "all"
    assert retrieval["recall_at_1"].between(0, 1).all() and (retrieval["recall_at_1"] <= retrieval["recall_at_m"]).all()
    robust = pd.read_csv(tables / "robust_backends.csv")
    studied = robust[robust["policy"] != "odometry"]
    assert set(studied["policy"]) == {"qcsa", "top1", "seqslam", "map_closures", "map_closures_gicp"}
    assert {"gaussian", "gnc_tls", "pcm"} <= set(studied["backend"])
    assert (studied["kept"] <= studied["factors"]).all()
    claims = pd.read_csv(tables / "claims.csv")
    assert not claims.loc[claims["table"] == "VI", "ours"].str.contains("table not built").any()


def test_the_map_closures_table_has_its_rows(finished_run):
    tables = finished_run / "results" / "library_test" / "tables"
    rows = pd.read_csv(tables / "map_closures.csv").set_index("policy")
    assert list(rows.index) == ["qcsa", "top1", "map_closures", "map_closures_gicp", "odometry"]
    assert rows.loc[["qcsa", "top1"], "families"].tolist() == [2, 2]  # config/test.yaml's two families
    assert rows.loc[["map_closures", "map_closures_gicp"], "families"].tolist() == [1, 1]
    # The gate only removes MapClosures' closures; every row's graph has a worst-sequence ATE.
    assert rows.loc["map_closures_gicp", "edges"] <= rows.loc["map_closures", "edges"]
    assert rows.loc["map_closures_gicp", "gate_evaluations"] == rows.loc["map_closures", "edges"]
    assert rows.loc["map_closures", "gate_evaluations"] == 0 and rows["ate_max"].notna().all()
    tex = (finished_run / "results" / "library_test" / "paper_tables" / "map_closures.tex").read_text()
    assert all(f"\n{name} & " in tex for name in ("QCSA", "Top1+G-ICP", "MapClosures", "MapClosures+G-ICP"))
    claims = pd.read_csv(tables / "claims.csv")
    assert (claims["table"] == "MapClosures").sum() == 4
    assert "MapClosures (its own front end" in (tables.parent / "paper_tables" / "runtime.tex").read_text()


def test_retimed_runtime_leaves_every_other_tracked_table_byte_identical(finished_run, tmp_path):
    # The timings are measured afresh (one core, so unlike the first run's); only runtime.tex may change.
    workdir = copy_workdir(finished_run, tmp_path / "retimed")
    tables = workdir / "results" / "library_test" / "paper_tables"
    before = {path.name: path.read_bytes() for path in tables.glob("*.tex")}
    result = run_snakemake(workdir, "all", "-j1", "--forcerun", "gate_timing")
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert {"gate_timing", "runtime_table", "claims_table"} <= set(planned_jobs(result.stdout + result.stderr))
    after = {path.name: path.read_bytes() for path in tables.glob("*.tex")}
    assert after.keys() == before.keys()
    assert [name for name in before if name != "runtime.tex" and after[name] != before[name]] == []


def test_tables_do_not_follow_the_cpu_kernels_the_caller_selects(finished_run, tmp_path):
    """The same tracked tables (timings aside) from a run whose caller switched NumPy's AVX-512 kernels off, as on a
    CPU without them: float64 exp, log, arctan2 and power round differently there (qcsa.cpu_kernels), and the
    tables differed between machine kinds before every job ran NumPy's baseline kernels."""
    result = run_snakemake(tmp_path, "all", env={"NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR"})
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    ours, theirs = (workdir / "results" / "library_test" for workdir in (finished_run, tmp_path))
    names = sorted(path.name for path in (ours / "paper_tables").glob("*.tex") if path.name != "runtime.tex")
    assert len(names) >= 10
    tex = {name: [(run / "paper_tables" / name).read_bytes() for run in (ours, theirs)] for name in names}
    assert [name for name, (mine, other) in tex.items() if mine != other] == []
    # Tables round; the arrays behind them must be the same bits too (poses, score matrices, LLR maps).
    for path in sorted((ours / "sequences").glob("*/keyframes.parquet")):
        pd.testing.assert_frame_equal(pd.read_parquet(path), pd.read_parquet(theirs / path.relative_to(ours)))
    arrays = sorted([*(ours / "scores").glob("*/*.npz"), *(ours / "calibration").glob("*/*/*.npz")])
    assert len(arrays) >= 4
    for path in arrays:
        with np.load(path) as mine, np.load(theirs / path.relative_to(ours)) as other:
            for key in mine.files:
                np.testing.assert_array_equal(mine[key], other[key], err_msg=f"{path.relative_to(ours)}: {key}")


def test_bad_config_fails_before_any_job(tmp_path):
    result = snakemake(tmp_path, "all", "--config", "qcsa={delta: high}")
    assert result.returncode != 0
    output = result.stdout + result.stderr
    assert "config key 'qcsa.delta': Input should be a valid number" in output
    assert not (tmp_path / "results").exists()
