import pandas as pd
import pytest
import yaml

from qcsa.config import ConfigError
from qcsa.pipeline.worlds import merge_overlay, pipeline_hash, world_run_config
from qcsa.report.claims_worlds import (
    CLAIMS_WORLDS_COLUMNS,
    claims_worlds_caption,
    claims_worlds_latex,
    holds_counts,
    world_blocks,
    write_claims_worlds,
)
from tests.conftest import ROOT


def _claims(*holds: str) -> pd.DataFrame:
    """Hand-made claims rows (the claims table's CSV columns), one per verdict, Tables I, I, II, ..."""
    tables = ["I", "I", "II", "III"][: len(holds)]
    return pd.DataFrame(
        {
            "table": tables,
            "claim": [f"claim {i}" for i in range(len(holds))],
            "paper": ["0.717 vs 0.542"] * len(holds),
            "ours": [f"{i}.0 vs 1.0" for i in range(len(holds))],
            "holds": list(holds),
        }
    )


def test_merge_overlay_merges_mappings_replaces_lists_and_removes_null_keys():
    base = {"a": {"x": 1, "y": [1, 2]}, "b": {"keep": 1, "drop": 2}, "c": 3}
    merged = merge_overlay(base, {"a": {"y": [9]}, "b": {"drop": None}, "c": 4, "d": {"new": 1}})
    assert merged == {"a": {"x": 1, "y": [9]}, "b": {"keep": 1}, "c": 4, "d": {"new": 1}}
    assert base["b"] == {"keep": 1, "drop": 2}  # the base is not modified


def test_every_world_overlay_gives_a_valid_config_with_its_own_folders():
    base = yaml.safe_load((ROOT / "config" / "config.yaml").read_text())
    overlays = sorted((ROOT / "config").glob("world_*.yaml"))
    assert len(overlays) >= 3
    for path in overlays:
        name = path.stem.removeprefix("world_")
        merged = world_run_config(base, yaml.safe_load(path.read_text()), name)
        assert merged["dataset"] == f"world_{name}"
        assert merged["descriptors"] and set(merged["descriptors"]) <= set(base["descriptors"])
    # The library study worlds run every family of the default (the learned ones with their shipped checkpoints).
    for name in ("ideal_repeats", "label_reverse"):
        merged = world_run_config(base, yaml.safe_load((ROOT / "config" / f"world_{name}.yaml").read_text()), name)
        assert merged["descriptors"] == base["descriptors"]
    with pytest.raises(ValueError, match="dataset: world_other"):
        world_run_config(base, {"dataset": "world_x", "paper_tables_dir": "results/world_x/paper_tables"}, "other")
    with pytest.raises(ConfigError, match="descriptors"):
        overlay = {"dataset": "world_x", "paper_tables_dir": "results/world_x/paper_tables", "descriptors": {
            name: None for name in base["descriptors"]}}
        world_run_config(base, overlay, "x")


def test_world_blocks_stack_claims_in_order_and_count_verdicts(tmp_path):
    blocks = {"default": ("library_sim", _claims("yes", "no", "n.a.")), "reverse": ("world_reverse", _claims(
        "yes", "yes", "no", "no"))}
    rows = world_blocks(blocks)
    assert tuple(rows.columns) == CLAIMS_WORLDS_COLUMNS
    assert rows["world"].tolist() == ["default"] * 3 + ["reverse"] * 4
    assert rows.loc[rows["world"] == "reverse", "dataset"].unique().tolist() == ["world_reverse"]
    pd.testing.assert_frame_equal(
        rows[rows["world"] == "default"].drop(columns=["world", "dataset"]).reset_index(drop=True),
        blocks["default"][1],
    )
    counts = holds_counts(rows)
    assert counts.index.tolist() == ["default", "reverse"]
    assert counts.loc["default"].tolist() == [1, 1, 1] and counts.loc["reverse"].tolist() == [2, 2, 0]
    with pytest.raises(ValueError, match="lack columns"):
        world_blocks({"bad": ("d", _claims("yes").drop(columns="holds"))})

    caption = claims_worlds_caption(
        {"default": "the default world", "reverse": "reverse revisits count"},
        {"default": ["a", "b"], "reverse": ["a"]},
        {"default": {"delta": [0.2, 0.3], "horizon": [[5, 11]]}, "reverse": {"delta": [0.3], "horizon": [[5, 7]]}},
    )
    latex = claims_worlds_latex(rows, caption)
    assert latex.count(r"\multicolumn{5}{l}") == 2
    assert "World default (dataset library\\_sim): 1 yes, 1 no, 1 n.a." in latex
    assert "World reverse (dataset world\\_reverse): 2 yes, 2 no, 0 n.a." in latex
    assert "families a, b" in latex and r"$\delta \in \{0.2, 0.3\}$" in latex and "[5, 7]" in latex
    write_claims_worlds(rows, tmp_path / "t.tex", tmp_path / "t.csv", caption)
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "t.csv", keep_default_na=False), rows)


def test_pipeline_hash_follows_the_sources(tmp_path):
    (tmp_path / "src" / "qcsa").mkdir(parents=True)
    (tmp_path / "Snakefile").write_text("rule all:\n")
    module = tmp_path / "src" / "qcsa" / "m.py"
    module.write_text("x = 1\n")
    first = pipeline_hash(tmp_path)
    (tmp_path / "notes.txt").write_text("not a source")
    assert pipeline_hash(tmp_path) == first
    module.write_text("x = 2\n")
    assert pipeline_hash(tmp_path) != first


def _claim_rows(lines: list[str]) -> list[str]:
    """The table rows of claims, without the timed ones (wall times differ between runs)."""
    return [line for line in lines if line.rstrip().endswith(r"\\") and " & " in line and "timed" not in line
            and not line.startswith("Table &")]


def test_the_tracked_study_table_repeats_the_tracked_claims_table():
    """paper_tables/claims_worlds.tex's default block is paper_tables/claims.tex row for row: the study reads the
    default run's claims, so the two must be regenerated in the same commit (they were once 2135 vs 2149 factors)."""
    tables = ROOT / "paper_tables"
    claims = _claim_rows((tables / "claims.tex").read_text().splitlines())
    study = (tables / "claims_worlds.tex").read_text().splitlines()
    start = next(i for i, line in enumerate(study) if line.startswith(r"\multicolumn") and "World default" in line)
    end = next((i for i in range(start + 1, len(study)) if study[i].startswith(r"\multicolumn")), len(study))
    assert _claim_rows(study[start + 1 : end]) == claims
