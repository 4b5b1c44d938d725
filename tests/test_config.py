import copy
import re
import subprocess
import sys
import tomllib

import pytest
import yaml

from qcsa.config import ConfigError, validate_config
from tests.conftest import ROOT


def test_default_and_test_configs_validate(default_config):
    validate_config(default_config)
    overlay = yaml.safe_load((ROOT / "config" / "test.yaml").read_text())
    merged = copy.deepcopy(default_config)
    _deep_merge(merged, overlay)
    config = validate_config(merged)
    assert config.sequences == overlay["sequences"]


def _deep_merge(base: dict, overlay: dict) -> None:
    """Snakemake's merge: mappings merge recursively, everything else is replaced."""
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(base.get(key), dict):
            _deep_merge(base[key], value)
        else:
            base[key] = value


def test_string_overrides_are_typed(default_config):
    # Snakemake delivers nested --config values as strings.
    default_config["qcsa"]["delta"] = "0.2"
    default_config["qcsa"]["horizon"] = ["5", "9"]
    config = validate_config(default_config)
    assert config.qcsa.delta == 0.2 and isinstance(config.qcsa.delta, float)
    assert config.qcsa.horizon == [5, 9]
    assert type(config.model_dump()["qcsa"]["delta"]) is float


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (("qcsa", "delta"), "high", r"qcsa\.delta': Input should be a valid number"),
        (("qcsa", "delta"), 1.5, r"qcsa\.delta': Input should be less than 1"),
        (("simulation", "lidar", "beams"), 0, r"simulation\.lidar\.beams': Input should be greater than 0"),
        (("qcsa", "representatives"), ["first", "centre"], r"qcsa\.representatives\.1'"),
        (("gate", "backend"), "icp", r"gate\.backend': Input should be 'small_gicp' or 'open3d'"),
        (("qcsa", "horizon"), [9, 5], r"qcsa\.horizon': Value error, horizon must be \[n_min, n_max\]"),
        (("sweeps", "horizon"), [[7, 5]], r"sweeps\.horizon\.0': Value error, horizon must be \[n_min, n_max\]"),
        (("qcsa", "llr_clip"), [2.0, -2.0], r"qcsa\.llr_clip': Value error, llr_clip must be"),
        # the [low, high] ranges of the four sections that have them
        (("simulation", "world", "ceiling_fixture_drop_m"), [0.15, 0.05], r"ceiling_fixture_drop_m must be \[low"),
        (("simulation", "world", "dynamic", "lane_gap_m"), [0.9, 0.4], r"lane_gap_m must be \[low, high\]"),
        (("simulation", "route", "loop_length_m"), [60.0, 35.0], r"loop_length_m must be \[low, high\]"),
        (("transfer", "world", "tree_crown_m"), [7.0, 3.0], r"tree_crown_m must be \[low, high\]"),
    ],
)
def test_bad_values_name_the_key(default_config, path, value, message):
    node = default_config
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    with pytest.raises(ConfigError, match=message):
        validate_config(default_config)


def test_a_section_error_names_the_section_without_dumping_it(default_config):
    default_config["llr_tests"]["reject_llr"] = 1.0
    with pytest.raises(ConfigError, match=r"config key 'llr_tests': Value error, llr_tests needs") as error:
        validate_config(default_config)
    assert "pair_quantile_gamma" not in str(error.value)


def test_unknown_and_missing_keys(default_config):
    default_config["qcsa"]["dleta"] = 0.2
    del default_config["labels"]["cluster_size_m"]
    with pytest.raises(ConfigError) as error:
        validate_config(default_config)
    text = str(error.value)
    assert "'qcsa.dleta': unknown key" in text
    assert "'labels.cluster_size_m': missing" in text


def test_simulated_sequences_need_routes(default_config):
    default_config["sequences"] = ["lib01", "nowhere"]
    with pytest.raises(ConfigError, match=r"\['nowhere'\] have no entry in simulation\.routes"):
        validate_config(default_config)


def test_conda_env_mirrors_pyproject_pins():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    pins = set(pyproject["dependencies"]) | set(pyproject["optional-dependencies"]["test"])
    conda = yaml.safe_load((ROOT / "envs" / "qcsa.yaml").read_text())
    pip_section = next(d["pip"] for d in conda["dependencies"] if isinstance(d, dict))
    assert set(pip_section) == pins
    assert all(re.fullmatch(r"[A-Za-z0-9_.-]+==[0-9][0-9A-Za-z.]*", pin) for pin in pins)


def test_exported_json_schema_is_current():
    import json

    from qcsa.config import config_json_schema

    exported = json.loads((ROOT / "workflow" / "schemas" / "config.schema.json").read_text())
    assert exported == config_json_schema(), "run: python tools/export_config_schema.py"


def test_config_readme_describes_every_section_in_file_order(default_config):
    readme = (ROOT / "config" / "README.md").read_text()
    sections = readme[: readme.index("\n## Overlays")]
    assert re.findall(r"^- \*\*`(\w+)`\*\*:", sections, flags=re.MULTILINE) == list(default_config)


def test_run_descriptors_selects_entries_and_keeps_the_aliasing_descriptor(default_config):
    assert validate_config(default_config).run_descriptor_names() == list(default_config["descriptors"])
    default_config["run_descriptors"] = ["minkloc3d_v2", "scan_context_pp"]
    assert validate_config(default_config).run_descriptor_names() == ["minkloc3d_v2", "scan_context_pp"]
    for names, message in (
        (["scan_context_pp", "nowhere"], r"must name distinct entries of descriptors.*unknown: \['nowhere'\]"),
        (["scan_context_pp", "scan_context_pp"], "must name distinct entries"),
        (["ring_pp"], r"aliasing\.descriptor 'scan_context_pp' is not one of the descriptors run: \['ring_pp'\]"),
    ):
        default_config["run_descriptors"] = names
        with pytest.raises(ConfigError, match=message):
            validate_config(default_config)


def test_snakefile_imports_and_config_check_do_not_import_heavy_modules():
    """A Snakemake start imports the rule files' modules and checks the config of every family: torch (~2 s to
    import), scipy.spatial (~0.4 s), Open3D, GTSAM and matplotlib must not be among the modules that pulls in, so
    the modules that need them import them where they are used."""
    statement = re.compile(r"^(?:from|import) qcsa\b(?:[^\n(]*\([^)]*\)|[^\n]*)", re.M)
    imports = [match.group(0) for path in sorted((ROOT / "workflow" / "rules").glob("*.smk"))
               for match in statement.finditer(path.read_text())]  # fmt: skip
    assert len(imports) >= 10  # the parse below must see the rule files' real import statements
    assert any("(" in line for line in imports)  # including the parenthesised multi-line ones
    program = "\n".join(
        [
            "import sys, yaml",
            *imports,
            "from qcsa.config import validate_config",
            f"validate_config(yaml.safe_load(open({str(ROOT / 'config' / 'config.yaml')!r})))",
            "from qcsa.descriptors.registry import BUILTINS",
            "assert len(BUILTINS) == 7, BUILTINS",
            "heavy = ('torch', 'scipy.spatial', 'open3d', 'gtsam', 'matplotlib')",
            "print(sorted(name for name in sys.modules if name in heavy))",
        ]
    )
    result = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]", result.stdout
