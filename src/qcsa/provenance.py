"""Which package sources a pipeline script depends on, as one hash.

Snakemake reruns a job when its script changes but not when a module the
script imports changes. Rules therefore carry, as a param, a hash of the
``qcsa`` modules their script imports (directly or transitively), so a code
change reruns exactly the jobs whose code it touches. Imports under
``if TYPE_CHECKING:`` do not count: they never run (annotations only).

A descriptor plugin (``"package.module:Class"``) lives outside ``qcsa``: its
module's provenance, :func:`module_provenance`, is added to the hash of the
jobs that run it.

``qcsa.config`` is one module per config section, and its ``__init__.py`` only
re-exports their names (a *facade*, :data:`FACADES`): ``from qcsa.config import
GateConfig`` depends on the module that defines ``GateConfig``
(``qcsa/config/gate.py``, which imports ``qcsa/config/base.py``), not on the
package's other sections. So editing one section's model reruns the jobs that
use that section, and only those; a script that validates the whole
configuration (``qcsa.config.root``) depends on every section. The values a job
uses reach it as params, which Snakemake tracks already.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib.metadata
import importlib.util
from pathlib import Path

PACKAGE = "qcsa"
PACKAGE_DIR = Path(__file__).resolve().parent
#: Packages whose ``__init__.py`` only re-exports names of their submodules: a name imported from one resolves to
#: the submodule that defines it. Only the whole package (``import qcsa.config``, ``from qcsa.config import *``, a
#: name the ``__init__.py`` does not re-export) depends on the ``__init__.py`` and, through it, every submodule.
FACADES = frozenset({"qcsa.config"})


@functools.cache
def _module_file(module: str) -> Path | None:
    """Source file of a ``qcsa`` module name, or None if it is not one (looked up once per process: hashing
    the fifty-odd scripts at Snakefile parsing asks for the same names about 30,000 times)."""
    parts = module.split(".")
    if parts[0] != PACKAGE:
        return None
    base = PACKAGE_DIR.joinpath(*parts[1:])
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


def _module_name(path: Path) -> str:
    relative = path.relative_to(PACKAGE_DIR).with_suffix("")
    parts = [PACKAGE, *relative.parts]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> frozenset[str]:
    """Absolute module names a source file imports (``from a import b`` yields a and a.b), parsed once per
    version of the file: Snakefile parsing hashes about fifty scripts that share most modules."""
    status = path.stat()
    return _parsed_imports(path, status.st_mtime_ns, status.st_size)


@functools.cache
def _parsed_imports(path: Path, mtime_ns: int, size: int) -> frozenset[str]:
    """:func:`_imports` of one version of the file (its modification time and size key the cache)."""
    package = _module_name(path) if path.name == "__init__.py" else _module_name(path).rpartition(".")[0]
    return frozenset(_imported_names(path, package))


def _imported_names(path: Path, package: str | None) -> set[str]:
    """Absolute module names the file imports; relative imports resolve against ``package`` (a script, which
    is in no package, passes None and its relative imports are skipped)."""
    names: set[str] = set()
    for node in _import_statements(path):
        if isinstance(node, ast.Import):
            names.update(_whole_facade(alias.name) for alias in node.names)
            continue
        if node.level:
            if package is None:
                continue
            base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1])
            module = f"{base}.{node.module}" if node.module else base
        else:
            module = node.module or ""
        names.add(module)  # a facade's own name resolves to no file: the names imported from it do
        names.update(_whole_facade(f"{module}.{alias.name}") for alias in node.names)
    return names


def _whole_facade(name: str) -> str:
    """``<facade>.*`` for an imported facade package itself (``import qcsa.config``, ``from qcsa import config``),
    whose attributes may be any of its names; any other name unchanged."""
    return f"{name}.*" if name in FACADES else name


def _reexports(package: str) -> dict[str, str]:
    """Name -> defining module of every name a facade package's ``__init__.py`` imports (re-exports)."""
    path = _module_file(package)
    status = path.stat()
    return _parsed_reexports(path, status.st_mtime_ns, status.st_size)


@functools.cache
def _parsed_reexports(path: Path, mtime_ns: int, size: int) -> dict[str, str]:
    """:func:`_reexports` of one version of the ``__init__.py`` (its modification time and size key the cache)."""
    package = _module_name(path)
    names = {}
    for node in _import_statements(path):
        if isinstance(node, ast.ImportFrom):
            base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1]) if node.level else ""
            module = ".".join(part for part in (base, node.module) if part)
            names.update({alias.asname or alias.name: module for alias in node.names})
    return names


def _resolve(name: str) -> Path | None:
    """The ``qcsa`` source file an imported name depends on, or None.

    A facade's own name resolves to nothing, ``<facade>.<submodule>`` to that submodule, a name it re-exports to
    the module that defines it, and ``<facade>.*`` or a name it does not re-export to its ``__init__.py`` (which
    imports every submodule).
    """
    if name in FACADES:
        return None
    package, _, attribute = name.rpartition(".")
    if package not in FACADES:
        return _module_file(name)
    if attribute != "*":
        submodule = _module_file(name)
        if submodule is not None:
            return submodule
        defining = _reexports(package).get(attribute)
        if defining is not None and defining != package:
            return _resolve(defining)
    return _module_file(package)


def _import_statements(path: Path) -> list[ast.Import | ast.ImportFrom]:
    """Every import statement of a source file, at any depth (in functions, classes, ``if`` and ``try`` blocks),
    except in the body of ``if TYPE_CHECKING:``, which never runs (annotations only).

    Walks statement bodies only: an import is always a statement, and skipping the expressions makes this
    several times faster than ``ast.walk``.
    """
    found, pending = [], [ast.parse(path.read_text(), filename=str(path))]
    while pending:
        node = pending.pop()
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            found.append(node)
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            block = getattr(node, field, None)
            if isinstance(block, list) and not (field == "body" and _type_checking_only(node)):
                pending.extend(block)
    return found


def _type_checking_only(node: ast.AST) -> bool:
    """Whether ``node`` is ``if TYPE_CHECKING:`` (or ``if typing.TYPE_CHECKING:``), whose body never runs."""
    if not isinstance(node, ast.If):
        return False
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _with_parents(module: str) -> list[str]:
    parts = module.split(".")
    return [".".join(parts[:i]) for i in range(1, len(parts) + 1)]


def dependency_files(script: str | Path) -> list[Path]:
    """Package source files a script needs, following imports inside ``qcsa`` (names imported from a facade
    package, :data:`FACADES`, lead to the submodules that define them)."""
    pending = list(_imported_names(Path(script), None))
    seen: set[Path] = set()
    while pending:
        for name in _with_parents(pending.pop()):
            path = _resolve(name)
            if path is not None and path not in seen:
                seen.add(path)
                pending.extend(_imports(path))
    return sorted(seen)


def code_hash(script: str | Path) -> str:
    """Short SHA-256 over the package sources the script depends on."""
    digest = hashlib.sha256()
    for path in dependency_files(script):
        digest.update(str(path.relative_to(PACKAGE_DIR)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def module_provenance(module: str) -> str:
    """Short SHA-256 of an importable module's file, or ``dist==version`` of its package if it has no file."""
    spec = importlib.util.find_spec(module)
    if spec is None:
        raise ModuleNotFoundError(f"no module named {module!r}")
    if spec.has_location and spec.origin and Path(spec.origin).is_file():
        return hashlib.sha256(Path(spec.origin).read_bytes()).hexdigest()[:16]
    top = module.split(".")[0]
    distributions = importlib.metadata.packages_distributions().get(top, [])
    if not distributions:
        raise ModuleNotFoundError(f"module {module!r} has neither a source file nor an installed distribution")
    return ",".join(f"{name}=={importlib.metadata.version(name)}" for name in sorted(distributions))
