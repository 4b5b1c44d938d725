import ast
import inspect
from pathlib import Path

import pytest

from qcsa.provenance import PACKAGE_DIR, code_hash, dependency_files

SCRIPTS = sorted((Path(__file__).resolve().parents[1] / "workflow" / "scripts").glob("*.py"))
# The scripts that read real data; every other job must not rerun when a reader changes.
READER_SCRIPTS = {"import_sequence.py", "kiss_icp_odometry.py", "import_transfer_sequence.py"}
READER_MODULES = ("io/kitti.py", "io/mulran.py", "io/helipr.py", "io/rosbag.py", "io/registry.py")


def test_dependencies_follow_imports_transitively(tmp_path):
    script = tmp_path / "script.py"
    script.write_text("from qcsa.io.sequence import load_sequence\nimport numpy\n")
    files = {p.relative_to(PACKAGE_DIR).as_posix() for p in dependency_files(script)}
    # The parent packages, sequence.py and what it imports (scans, files, errors, poses).
    assert {"__init__.py", "io/__init__.py", "io/sequence.py", "io/scans.py", "io/files.py", "poses.py"} <= files
    assert not any(f.startswith(("descriptors/", "report/", "gate/")) for f in files)
    assert not set(READER_MODULES) & files
    assert not any(f.startswith("config/") for f in files)


@pytest.mark.parametrize(
    "source",
    [
        "def f():\n    import qcsa.segments\n",
        "try:\n    pass\nexcept ImportError:\n    import qcsa.segments\n",
        "try:\n    pass\nfinally:\n    import qcsa.segments\n",
        "if True:\n    pass\nelse:\n    import qcsa.segments\n",
        "class C:\n    def g(self):\n        with open('x'):\n            import qcsa.segments\n",
    ],
    ids=["function", "except", "finally", "else", "method-with"],
)
def test_imports_inside_functions_and_blocks_count(tmp_path, source):
    script = tmp_path / "script.py"
    script.write_text(source)  # one nested import and nothing else, so no other import can reach the module
    assert PACKAGE_DIR / "segments.py" in dependency_files(script)


@pytest.mark.parametrize("module", READER_MODULES)
def test_only_the_reader_scripts_depend_on_a_reader_module(module):
    reader = PACKAGE_DIR / module
    dependent = {script.name for script in SCRIPTS if reader in dependency_files(script)}
    offenders = sorted(dependent - READER_SCRIPTS)
    assert not offenders, f"{module} is in the code-hash closure of {offenders}"
    assert dependent == READER_SCRIPTS  # the readers' own jobs do rerun when it changes


def test_editing_rosbag_changes_only_the_reader_scripts_hashes(monkeypatch):
    before = {script.name: code_hash(script) for script in SCRIPTS}
    rosbag = PACKAGE_DIR / "io" / "rosbag.py"
    read_bytes = Path.read_bytes
    # An edit of rosbag.py as code_hash sees it (the source is parsed with read_text, hashed with read_bytes).
    monkeypatch.setattr(Path, "read_bytes", lambda path: read_bytes(path) + (b"# edit" if path == rosbag else b""))
    changed = {name for name, digest in before.items() if code_hash(SCRIPTS[0].parent / name) != digest}
    offenders = sorted(changed - READER_SCRIPTS)
    assert not offenders, f"editing io/rosbag.py changes the code hash of {offenders}"
    assert changed == READER_SCRIPTS


def test_gate_table_readers_do_not_depend_on_registration():
    # The factor jobs read gate tables; a change to the G-ICP backends must not rerun them. The gate and the
    # runtime table's gate timing (which times registrations afresh) register pairs themselves, and so does the
    # transfer gate; the runtime table shares the timing module (qcsa.diagnostics.runtime).
    registration = PACKAGE_DIR / "gate" / "registration.py"
    dependent = {script.name for script in SCRIPTS if registration in dependency_files(script)}
    assert dependent == {"gate.py", "gate_timing.py", "runtime_table.py", "transfer_gate.py"}, (
        f"gate/registration.py is in the code-hash closure of {sorted(dependent)}"
    )


CONFIG_DIR = PACKAGE_DIR / "config"
# What editing one section's model reruns: (section module, scripts that read the section, scripts that do not).
SECTION_EDITS = [
    ("gate.py", {"gate.py", "top1_factors.py", "transfer_gate.py"},
     {"reference_labels.py", "extract_descriptors.py", "score_matrix.py", "simulate_sequence.py"}),
    ("labels.py", {"reference_labels.py", "calibration.py", "pgo.py"},
     {"gate.py", "extract_descriptors.py", "score_matrix.py", "simulate_sequence.py"}),
    ("qcsa.py", {"qcsa_proposals.py", "qcsa_factors.py", "calibration.py", "claims_table.py"},
     {"top1_factors.py", "gate.py", "reference_labels.py", "score_matrix.py"}),
    ("world.py", {"simulate_sequence.py", "dataset_figures.py", "simulate_transfer_sequence.py"},
     {"gate.py", "reference_labels.py", "import_sequence.py", "transfer_anchors.py"}),
    ("bridge.py", {"simulate_transfer_sequence.py", "transfer_anchors.py", "import_transfer_sequence.py"},
     {"simulate_sequence.py", "gate.py", "reference_labels.py"}),
]  # fmt: skip


def config_modules(script: Path) -> set[str]:
    """File names of the ``qcsa/config/`` modules in a script's code-hash closure."""
    return {path.name for path in dependency_files(script) if path.parent == CONFIG_DIR}


def config_names(script: Path) -> set[str]:
    """The names a script imports from ``qcsa.config`` itself (its own import statements)."""
    tree = ast.parse(script.read_text())
    return {
        alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.module == "qcsa.config"
        for alias in node.names
    }


def defining_files(names: set[str]) -> set[Path]:
    """The source file of each class or function among ``names`` of ``qcsa.config``, by the object's own module
    (not by qcsa.provenance's reading of the re-exports)."""
    import qcsa.config

    objects = [getattr(qcsa.config, name) for name in names]
    code = [obj for obj in objects if inspect.isclass(obj) or inspect.isfunction(obj)]
    return {Path(inspect.getsourcefile(obj)).resolve() for obj in code}


def test_a_config_name_depends_on_the_section_module_that_defines_it(tmp_path):
    # qcsa/config/__init__.py only re-exports: neither it nor another section's module is part of the hash.
    script = tmp_path / "script.py"
    script.write_text("from qcsa.config import GateConfig\n")
    assert config_modules(script) == {"gate.py", "base.py"}
    script.write_text("from qcsa.config import LabelsConfig, validate_subset\nimport qcsa.labels\n")
    assert config_modules(script) == {"labels.py", "base.py"}
    script.write_text("import qcsa.config.pgo\n")
    assert config_modules(script) == {"pgo.py", "base.py"}


@pytest.mark.parametrize(
    "source",
    [
        "from qcsa.config import validate_config\n",
        "from qcsa.config.root import PipelineConfig\n",
        "import qcsa.config\n",
        "from qcsa import config\n",
        "from qcsa.config import *\n",
    ],
    ids=["validate_config", "root", "import-package", "from-qcsa-import-config", "star"],
)
def test_the_whole_configuration_depends_on_every_section(tmp_path, source):
    script = tmp_path / "script.py"
    script.write_text(source)
    sections = {path.name for path in CONFIG_DIR.glob("*.py")} - {"__init__.py"}
    assert len(sections) > 20 and sections <= config_modules(script)


def test_every_config_model_a_script_imports_is_in_its_hash():
    readers = {script.name: config_names(script) for script in SCRIPTS if config_names(script)}
    assert len(readers) >= 35  # the scripts validate their params with the section models
    missing = {
        name: sorted(path.name for path in defining_files(names) - set(dependency_files(SCRIPTS[0].parent / name)))
        for name, names in readers.items()
    }
    assert not {name: files for name, files in missing.items() if files}
    # The one script that validates the whole configuration depends on every section.
    assert "weights_training.py" in config_modules(SCRIPTS[0].parent / "claims_worlds_config.py")


@pytest.mark.parametrize(("section", "readers", "others"), SECTION_EDITS, ids=[edit[0] for edit in SECTION_EDITS])
def test_editing_a_section_module_changes_only_its_readers_hashes(monkeypatch, section, readers, others):
    before = {script.name: code_hash(script) for script in SCRIPTS}
    module = CONFIG_DIR / section
    read_bytes = Path.read_bytes
    # An edit of the section's module as code_hash sees it (as in the rosbag test below).
    monkeypatch.setattr(Path, "read_bytes", lambda path: read_bytes(path) + (b"# edit" if path == module else b""))
    changed = {name for name, digest in before.items() if code_hash(SCRIPTS[0].parent / name) != digest}
    # Every script that imports a model of the section, whatever the resolver makes of the re-exports.
    direct = {script.name for script in SCRIPTS if module in defining_files(config_names(script))}
    assert readers <= changed and direct <= changed and "claims_worlds_config.py" in changed
    assert not others & changed, f"editing config/{section} changes the code hash of {sorted(others & changed)}"


def test_imports_for_type_checking_only_do_not_count(tmp_path):
    # Their bodies never run: training_config annotates with PipelineConfig, and the descriptor jobs that import
    # it must not depend on every config section.
    script = tmp_path / "script.py"
    script.write_text(
        "import typing\nfrom typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    import qcsa.segments\nelse:\n    import qcsa.poses\n"
        "if typing.TYPE_CHECKING:\n    import qcsa.calibration\n"
    )
    files = dependency_files(script)
    assert PACKAGE_DIR / "poses.py" in files
    assert PACKAGE_DIR / "segments.py" not in files and PACKAGE_DIR / "calibration.py" not in files
    extract = SCRIPTS[0].parent / "extract_descriptors.py"
    assert PACKAGE_DIR / "descriptors" / "learned" / "training_config.py" in dependency_files(extract)
    assert "root.py" not in config_modules(extract)


def test_hash_changes_only_with_imported_code(tmp_path):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("from qcsa.poses import wrap_angle\n")
    b.write_text("from qcsa.metrics.trajectory import ate_xy_rmse\n")
    assert code_hash(a) != code_hash(b)
    # Editing the script itself (Snakemake tracks that) leaves the package hash alone.
    before = code_hash(a)
    a.write_text("from qcsa.poses import wrap_angle  # comment\n")
    assert code_hash(a) == before
