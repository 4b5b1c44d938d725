"""``descriptors``: the descriptor families, ``name: {kind, params}``, checked against the family's constructor
(:mod:`qcsa.descriptors.registry`)."""

from __future__ import annotations

import importlib
from typing import Any

from pydantic import ValidationInfo, field_validator

from qcsa.config.base import Section


def descriptor_registry():
    # Imported by name: qcsa.provenance follows import statements, and the code hash of
    # every script importing this module must not include the descriptor families.
    return importlib.import_module("qcsa.descriptors.registry")


class DescriptorEntry(Section):
    """One descriptor family: a built-in name or "package.module:Class", and its constructor's keyword arguments."""

    kind: str
    params: dict[str, Any]

    @field_validator("kind")
    @classmethod
    def _known_kind(cls, kind: str) -> str:
        descriptor_registry().resolve_kind(kind)
        return kind

    @field_validator("params")
    @classmethod
    def _typed_params(cls, params: dict[str, Any], info: ValidationInfo) -> dict[str, Any]:
        if "kind" not in info.data:  # the bad kind is reported instead
            return params
        return descriptor_registry().validate_params(info.data["kind"], params)
