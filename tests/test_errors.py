"""Every exception class the package defines derives from the one root, qcsa.errors.QcsaError."""

import ast
import importlib
import inspect

from qcsa.errors import QcsaError
from tests.conftest import ROOT

PACKAGE_DIR = ROOT / "src" / "qcsa"


def _modules_defining_exceptions() -> list[str]:
    """Modules with a class whose name ends in Error (found in the sources, so no module is imported blindly)."""
    names = []
    for path in sorted(PACKAGE_DIR.rglob("*.py")):
        tree = ast.parse(path.read_text())
        if any(isinstance(node, ast.ClassDef) and node.name.endswith("Error") for node in tree.body):
            names.append(".".join(path.relative_to(PACKAGE_DIR.parent).with_suffix("").parts))
    return names


def test_every_error_of_the_package_is_a_qcsa_error():
    modules = _modules_defining_exceptions()
    assert len(modules) >= 10  # the scan must see the package's real error modules
    found = []
    for name in modules:
        module = importlib.import_module(name)
        for _, cls in inspect.getmembers(module, inspect.isclass):
            if cls.__module__ == name and issubclass(cls, BaseException):
                found.append(cls)
                assert issubclass(cls, QcsaError), f"{name}.{cls.__name__} does not derive from QcsaError"
    assert len(found) >= 15


def test_errors_keep_their_builtin_type():
    from qcsa.config import ConfigError
    from qcsa.io.errors import QcsaFormatError
    from qcsa.pipeline.plan import PlanError

    for cls in (ConfigError, QcsaFormatError, PlanError):
        assert issubclass(cls, ValueError) and issubclass(cls, QcsaError)
