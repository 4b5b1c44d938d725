"""End to end on config/test.yaml: proposals -> gate -> factors -> PGO -> tables, and the gate cache.

The second part adds a policy through a scratch Snakefile that includes the
repository's: its proposals are the Top1 pairs plus the rank-2 candidate of
every tenth query, so re-running the gate must register exactly those rank-2
pairs that no earlier policy (Top1, QCSA, SeqSLAM) proposed, and nothing else.
"""

import re

import pandas as pd
import pytest
import yaml

from qcsa.admission.factors import FactorSet
from qcsa.admission.proposals import read_proposals
from qcsa.gate.table import lookup, read_gate_table
from tests.conftest import ROOT
from tests.workflow.conftest import copy_workdir, run_snakemake

pytestmark = pytest.mark.workflow

RESULTS = "results/library_test"
SEQUENCES = ("t01", "t02")
# The families config/test.yaml runs.
DESCRIPTORS = tuple(yaml.safe_load((ROOT / "config" / "test.yaml").read_text())["run_descriptors"])
TARGETS = [
    f"{RESULTS}/paper_tables/lib_sparse.tex",
    f"{RESULTS}/paper_tables/icp_dependence.tex",
    *(f"{RESULTS}/figures/trajectories/top1/{seq}.png" for seq in SEQUENCES),
]
# The second policy's gate jobs are re-run for one descriptor (the others would behave the same).
SECOND_DESCRIPTOR = "scan_context_pp"
GATE_TABLES = [f"{RESULTS}/gate/{SECOND_DESCRIPTOR}/{seq}.parquet" for seq in SEQUENCES]
COUNTER = re.compile(r"gate counter: requested (\d+), newly registered (\d+), reused (\d+)")

SECOND_POLICY = f'''
include: "{ROOT / "Snakefile"}"


rule top2_proposals:
    input:
        scores=expand(f"{{RESULTS}}/scores/{{{{descriptor}}}}/{{{{seq}}}}.npz", seq=SEQUENCES, allow_missing=True),
    output:
        f"{{RESULTS}}/proposals/top2/{{{{descriptor}}}}.parquet",
    log:
        f"{{LOGS}}/top2_proposals/{{{{descriptor}}}}.log",
    run:
        import pandas as pd
        from qcsa.admission.proposals import write_proposals
        from qcsa.admission.top1 import top1_proposals
        from qcsa.scores.storage import ScoreFile

        tables = []
        for path in input.scores:
            score_file = ScoreFile.load(path)
            top1 = top1_proposals(score_file)
            q = top1["q"].to_numpy()
            second = score_file.topm_idx[q, 1]
            rank2 = top1.assign(t=second, rank=2, score=score_file.topm_score[q, 1], yaw=score_file.topm_yaw[q, 1])
            tables += [top1, rank2[(second >= 0) & (q % 10 == 0)]]
        write_proposals(pd.concat(tables, ignore_index=True).assign(role="top2"), output[0])


PLAN.proposal_policies.append("top2")
'''


def snakemake(workdir, snakefile, *args):
    return run_snakemake(workdir, *args, snakefile=snakefile)


def gate_counters(workdir, descriptors) -> dict[tuple[str, str], tuple[int, int, int]]:
    """(requested, newly registered, reused) from the last counter line of the descriptors' gate logs."""
    counters = {}
    for descriptor in descriptors:
        for seq in SEQUENCES:
            log = (workdir / "logs" / "library_test" / "gate" / descriptor / f"{seq}.log").read_text()
            counters[descriptor, seq] = tuple(int(n) for n in COUNTER.findall(log)[-1])
    return counters


@pytest.fixture(scope="module")
def runs(finished_workflow, tmp_path_factory):
    """A copy of the finished test run with its gate counters and tables, then after adding the second policy."""
    workdir = copy_workdir(finished_workflow, tmp_path_factory.mktemp("backend") / "workdir")
    before = {
        "counters": gate_counters(workdir, DESCRIPTORS),
        "gate": [read_gate_table(workdir / path) for path in GATE_TABLES],
        "nothing_to_do": snakemake(workdir, ROOT / "Snakefile", "-n", *TARGETS),
    }
    # Snakemake takes the Snakefile's directory as workflow.basedir: give the scratch one the repo's layout.
    scratch = tmp_path_factory.mktemp("scratch_workflow")
    for name in ("workflow", "config"):
        (scratch / name).symlink_to(ROOT / name)
    (scratch / "Snakefile").write_text(SECOND_POLICY)
    second = snakemake(workdir, scratch / "Snakefile", *GATE_TABLES)
    assert second.returncode == 0, second.stdout[-3000:] + second.stderr[-3000:]
    after = {
        "counters": gate_counters(workdir, [SECOND_DESCRIPTOR]),
        "gate": [read_gate_table(workdir / path) for path in GATE_TABLES],
    }
    return workdir, before, after


def test_backend_writes_tables_figures_and_metrics(runs):
    workdir, before, _ = runs
    results = workdir / RESULTS
    lib_sparse = pd.read_csv(results / "tables" / "lib_sparse.csv")
    columns = ("descriptor", "policy", "edges", "P", "R", "FA_1k", "gicp_q", "ate_mean", "ate_max", "wrong_meas_share")
    assert set(columns) <= set(lib_sparse.columns)
    assert set(lib_sparse["descriptor"]) == {*DESCRIPTORS, "Aggregate"}
    assert lib_sparse["policy"].tolist().count("odometry") == 1
    top1 = lib_sparse[lib_sparse["policy"] == "top1"]
    assert (top1["gicp_q"] == 1.0).all() and (top1["ate_mean"] > 0).all()
    icp = pd.read_csv(results / "tables" / "icp_dependence.csv")
    expected_rows = [["Top1", "off"], ["Top1", "on"], ["QCSA", "off"], ["QCSA", "on"]]
    assert icp[["method", "gate"]].to_numpy().tolist() == expected_rows
    assert (icp["tp"] + icp["fp"] == icp["adm"]).all() and icp["adm"].iloc[0] >= icp["adm"].iloc[1]
    for name in ("lib_sparse", "icp_dependence"):
        assert r"\toprule" in (results / "paper_tables" / f"{name}.tex").read_text()
    for seq in SEQUENCES:
        assert (results / "figures" / "trajectories" / "top1" / f"{seq}.png").stat().st_size > 10_000
    factors = FactorSet.load(results / "factors" / "top1_gate_off" / f"{DESCRIPTORS[-1]}.parquet")
    proposals = read_proposals(results / "proposals" / "top1" / f"{DESCRIPTORS[-1]}.parquet")
    assert len(factors.factors) == len(proposals)  # gate off: every Top1 proposal is a factor
    assert "Nothing to be done" in before["nothing_to_do"].stdout + before["nothing_to_do"].stderr


def test_second_policy_registers_only_pairs_never_gated(runs):
    workdir, before, after = runs
    results = workdir / RESULTS
    for requested, registered, reused in before["counters"].values():
        assert registered == requested and reused == 0
    proposal_files = (results / "proposals").glob(f"*/{SECOND_DESCRIPTOR}.parquet")
    tables = {path.parent.name: read_proposals(path) for path in proposal_files}
    assert {"top1", "qcsa", "seqslam", "top2"} <= set(tables)

    def pairs(policy, seq):
        table = tables[policy]
        return set(map(tuple, table.loc[table["seq"] == seq, ["q", "t"]].to_numpy()))

    for seq in SEQUENCES:
        old = set().union(*(pairs(policy, seq) for policy in tables if policy != "top2"))  # every earlier policy
        union = old | pairs("top2", seq)
        requested, registered, reused = after["counters"][SECOND_DESCRIPTOR, seq]
        assert (requested, registered, reused) == (len(union), len(union - old), len(old))
        cache = read_gate_table(next((results / "gate_cache" / SECOND_DESCRIPTOR / seq).glob("*.parquet")))
        assert len(cache) == len(union)
        gated = read_gate_table(results / "gate" / SECOND_DESCRIPTOR / f"{seq}.parquet")
        assert set(map(tuple, gated[["q", "t"]].to_numpy())) == union
    assert any(registered > 0 for _, registered, _ in after["counters"].values())
    # The earlier rows come back unchanged (same transforms, same runtime): they were not registered again.
    for old, new in zip(before["gate"], after["gate"], strict=True):
        pd.testing.assert_frame_equal(lookup(new, old[["q", "t"]].to_numpy()), old)
