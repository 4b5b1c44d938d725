"""The descriptor registry: built-in families by name, user classes by ``"package.module:Class"``.

A config entry ``{kind: ..., params: {...}}`` names a class implementing
:class:`qcsa.descriptors.Descriptor`; ``params`` are its constructor's keyword
arguments. They are checked, and converted (Snakemake passes nested
``--config`` values as strings), against the constructor's signature: its type
annotations (pydantic types and constraints included) and which arguments are
required. The module of a user class must be importable by the Python that
runs the pipeline (installed, or on ``PYTHONPATH``).
"""

from __future__ import annotations

import importlib
import inspect
import re
import typing
from typing import Any

from pydantic import ConfigDict, ValidationError, create_model

from qcsa.descriptors.base import Descriptor
from qcsa.descriptors.learned.descriptor import LoGG3DNetDescriptor, MinkLoc3Dv2Descriptor, OverlapTransformer
from qcsa.descriptors.lidar_iris import LidarIris
from qcsa.descriptors.ndt_map_code import NdtMapCode
from qcsa.descriptors.ring_pp import RingPP
from qcsa.descriptors.scan_context_pp import ScanContextPP
from qcsa.errors import QcsaError

BUILTINS: dict[str, type[Descriptor]] = {
    "lidar_iris": LidarIris,
    "logg3d_net": LoGG3DNetDescriptor,
    "minkloc3d_v2": MinkLoc3Dv2Descriptor,
    "ndt_map_code": NdtMapCode,
    "overlap_transformer": OverlapTransformer,
    "ring_pp": RingPP,
    "scan_context_pp": ScanContextPP,
}

_IDENTIFIER = r"[A-Za-z_][A-Za-z0-9_]*"
_PLUGIN_KIND = re.compile(rf"^{_IDENTIFIER}(\.{_IDENTIFIER})*:{_IDENTIFIER}$")


def descriptor_label(name: str) -> str:
    """The table label of configured family ``name``: a built-in family's ``label``, any other name as it is."""
    return BUILTINS[name].label if name in BUILTINS else name


class DescriptorKindError(QcsaError, ValueError):
    """A descriptor kind that is neither a built-in nor an importable Descriptor class."""


def _builtin_list() -> str:
    return ", ".join(sorted(BUILTINS))


def resolve_kind(kind: str) -> type[Descriptor]:
    """The Descriptor class of a built-in name or a ``"package.module:Class"`` path."""
    if kind in BUILTINS:
        return BUILTINS[kind]
    if not _PLUGIN_KIND.match(kind):
        raise DescriptorKindError(
            f"unknown descriptor kind {kind!r}: expected a built-in ({_builtin_list()}) "
            'or "package.module:Class" for your own Descriptor subclass'
        )
    module_name, class_name = kind.split(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise DescriptorKindError(
            f"descriptor kind {kind!r}: cannot import module {module_name!r} ({exc}); it must be importable "
            f"by the Python running the pipeline (installed or on PYTHONPATH). Built-ins: {_builtin_list()}"
        ) from None
    cls = getattr(module, class_name, None)
    if not inspect.isclass(cls):
        raise DescriptorKindError(f"descriptor kind {kind!r}: module {module_name!r} has no class {class_name!r}")
    if not issubclass(cls, Descriptor):
        raise DescriptorKindError(
            f"descriptor kind {kind!r}: {class_name} must subclass qcsa.descriptors.Descriptor"
        )
    if inspect.isabstract(cls):
        missing = ", ".join(sorted(cls.__abstractmethods__))
        raise DescriptorKindError(f"descriptor kind {kind!r}: {class_name} does not implement {missing}")
    return cls


def plugin_module(kind: str) -> str | None:
    """The module name of a ``"package.module:Class"`` kind; None for a built-in (a ``qcsa`` module)."""
    return None if kind in BUILTINS else kind.split(":")[0]


def validate_params(kind: str, params: dict[str, Any]) -> dict[str, Any]:
    """``params`` checked and converted against the constructor of ``kind``; ValueError lists every problem."""
    cls = resolve_kind(kind)
    signature = inspect.signature(cls)
    try:
        hints = typing.get_type_hints(cls.__init__, include_extras=True)
    except (NameError, TypeError):  # annotations that cannot be resolved at run time: accept any value
        hints = {}
    fields: dict[str, Any] = {}
    extra = "forbid"
    for name, parameter in signature.parameters.items():
        if parameter.kind is parameter.VAR_KEYWORD:
            extra = "allow"
        elif parameter.kind is parameter.POSITIONAL_ONLY:
            raise DescriptorKindError(f"descriptor kind {kind!r}: constructor argument {name!r} is positional-only")
        elif parameter.kind is not parameter.VAR_POSITIONAL:
            default = ... if parameter.default is parameter.empty else parameter.default
            fields[name] = (hints.get(name, Any), default)
    model = create_model(f"{cls.__name__}Params", __config__=ConfigDict(extra=extra), **fields)
    try:
        return model.model_validate(params).model_dump()
    except ValidationError as exc:
        problems = "; ".join(
            f"{'.'.join(str(p) for p in error['loc'])}: "
            + ("unexpected parameter" if error["type"] == "extra_forbidden" else error["msg"])
            for error in exc.errors(include_url=False)
        )
        arguments = ", ".join(signature.parameters)
        raise ValueError(f"bad params for descriptor kind {kind!r} ({cls.__name__}: {arguments}): {problems}") from None


def build_descriptor(kind: str, params: dict[str, Any]) -> Descriptor:
    """An instance of ``kind`` constructed with the checked ``params`` as keyword arguments."""
    return resolve_kind(kind)(**validate_params(kind, params))
