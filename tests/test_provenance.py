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
    assert "config.py" not in files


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


def test_config_module_is_not_tracked(tmp_path):
    # Config values reach jobs as params; the type declarations must not rerun every job.
    script = tmp_path / "script.py"
    script.write_text("from qcsa.config import LabelsConfig\nfrom qcsa.labels import labels_from_keyframes\n")
    files = {p.relative_to(PACKAGE_DIR).as_posix() for p in dependency_files(script)}
    assert "labels.py" in files and "config.py" not in files


def test_hash_changes_only_with_imported_code(tmp_path):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("from qcsa.poses import wrap_angle\n")
    b.write_text("from qcsa.metrics.trajectory import ate_xy_rmse\n")
    assert code_hash(a) != code_hash(b)
    # Editing the script itself (Snakemake tracks that) leaves the package hash alone.
    before = code_hash(a)
    a.write_text("from qcsa.poses import wrap_angle  # comment\n")
    assert code_hash(a) == before
