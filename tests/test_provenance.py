from qcsa.provenance import PACKAGE_DIR, code_hash, dependency_files


def test_dependencies_follow_imports_transitively(tmp_path):
    script = tmp_path / "script.py"
    script.write_text("from qcsa.io import load_sequence\nimport numpy\n")
    files = {p.relative_to(PACKAGE_DIR).as_posix() for p in dependency_files(script)}
    # qcsa.io re-exports sequence/scans/keyframes/reader, which import qcsa.poses.
    assert {"__init__.py", "io/__init__.py", "io/sequence.py", "io/scans.py", "poses.py"} <= files
    assert not any(f.startswith(("descriptors/", "report/")) for f in files)
    assert "config.py" not in files


def test_config_module_is_not_tracked(tmp_path):
    # Config values reach jobs as params; the type declarations must not rerun every job.
    script = tmp_path / "script.py"
    script.write_text("from qcsa.config import LabelsConfig\nfrom qcsa.labels import labels_from_keyframes\n")
    files = {p.relative_to(PACKAGE_DIR).as_posix() for p in dependency_files(script)}
    assert "labels.py" in files and "config.py" not in files


def test_hash_changes_only_with_imported_code(tmp_path):
    a, b = tmp_path / "a.py", tmp_path / "b.py"
    a.write_text("from qcsa.poses import wrap_angle\n")
    b.write_text("from qcsa.metrics import ate_xy_rmse\n")
    assert code_hash(a) != code_hash(b)
    # Editing the script itself (Snakemake tracks that) leaves the package hash alone.
    before = code_hash(a)
    a.write_text("from qcsa.poses import wrap_angle  # comment\n")
    assert code_hash(a) == before
