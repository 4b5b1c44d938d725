"""The layout rules of docs/architecture.md: thin scripts, a thin common.smk, import-free package __init__ files."""

import ast

import pytest

from tests.conftest import ROOT

SCRIPTS = sorted((ROOT / "workflow" / "scripts").glob("*.py"))


def code_lines(path) -> int:
    """Lines of a Python file that hold code: not blank, not a comment, not the module docstring."""
    source = path.read_text()
    body = ast.parse(source).body
    docstring = set()
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        docstring = set(range(body[0].lineno, body[0].end_lineno + 1))
    return sum(1 for number, line in enumerate(source.splitlines(), 1)
               if line.strip() and not line.strip().startswith("#") and number not in docstring)  # fmt: skip


@pytest.mark.parametrize("script", SCRIPTS, ids=lambda path: path.name)
def test_workflow_scripts_are_thin(script):
    assert code_lines(script) <= 45, f"{script.name}: move the computation into src/qcsa"


def test_code_lines_skip_the_docstring_comments_and_blank_lines(tmp_path):
    path = tmp_path / "s.py"
    path.write_text('"""Doc\n\nstring."""\n\n# comment\nimport os\n\nx = 1  # trailing\n')
    assert code_lines(path) == 2


def test_common_smk_stays_thin():
    assert len((ROOT / "workflow" / "rules" / "common.smk").read_text().splitlines()) <= 200


#: The two packages that re-export: qcsa.config (a facade, qcsa.provenance.FACADES) and qcsa.descriptors (the
#: plugin interface qcsa.descriptors.Descriptor, its base module only).
REEXPORTING = {"config", "descriptors"}


def test_package_init_files_import_nothing_but_the_two_interfaces():
    """A job's code hash holds the modules its script imports: an importing __init__.py would put every submodule
    into every job's hash (qcsa.provenance)."""
    for init in sorted((ROOT / "src" / "qcsa").rglob("__init__.py")):
        if init.parent.name in REEXPORTING and init.parent.parent.name == "qcsa":
            continue
        imports = [n for n in ast.walk(ast.parse(init.read_text())) if isinstance(n, (ast.Import, ast.ImportFrom))]
        assert not imports, init.relative_to(ROOT)
