"""What every config section shares: the strict model base, the field types, and the error type and messages.

``config/config.yaml`` is the single source of default values: the section models
declare types and admissible ranges only, so every field is required and a key
missing from the merged configuration is an error, never a silent fallback.

Imports no section module: a job's code hash (:mod:`qcsa.provenance`) covers the
section modules its script uses and this one.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError, create_model

from qcsa.errors import QcsaError

Name = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_-]*$")]
PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]
Probability = Annotated[float, Field(ge=0, le=1)]
PositiveInt = Annotated[int, Field(gt=0)]
NonNegativeInt = Annotated[int, Field(ge=0)]
#: A [min, max] pair of positive values (sizes, heights, lengths drawn uniformly between them).
PositiveRange = Annotated[list[PositiveFloat], Field(min_length=2, max_length=2)]


def check_ordered_ranges(section: BaseModel, names: tuple[str, ...]) -> None:
    """Raise ValueError naming the first of ``section``'s [low, high] fields ``names`` with low > high."""
    for name in names:
        low, high = getattr(section, name)
        if low > high:
            raise ValueError(f"{name} must be [low, high] with low <= high")


def _horizon(horizon: list[int]) -> list[int]:
    if horizon[0] > horizon[1]:
        raise ValueError("horizon must be [n_min, n_max] with n_min <= n_max")
    return horizon


#: A segment horizon [n_min, n_max] in keyframes; the main value and every sweep value obey the same rule.
Horizon = Annotated[list[PositiveInt], Field(min_length=2, max_length=2), AfterValidator(_horizon)]


class ConfigError(QcsaError, ValueError):
    """Invalid configuration: names the key path and the expected form."""


class Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, defer_build=True)


#: The config template of each real-data source kind, named in its errors.
SOURCE_TEMPLATES = {
    "kitti": "config/kitti.yaml",
    "mulran": "config/mulran.yaml",
    "helipr": "config/helipr.yaml",
    "rosbag": "config/snulib.yaml",
}


def _key_and_template(loc: tuple[Any, ...]) -> tuple[str, str]:
    """The dotted config key of an error location and the config file that documents it.

    Pydantic puts the tag of a real-data source in the location (``source.kitti.root``): the key the
    user writes is ``source.root``, documented in that kind's template (``config/kitti.yaml``). The same holds
    for ``transfer.source`` (``transfer.source.helipr.root`` -> ``transfer.source.root``).
    """
    if len(loc) > 2 and loc[0] == "source" and loc[1] in SOURCE_TEMPLATES:
        return ".".join(str(part) for part in (loc[0], *loc[2:])), SOURCE_TEMPLATES[loc[1]]
    if len(loc) > 2 and loc[:2] == ("transfer", "source") and loc[2] in SOURCE_TEMPLATES:
        return ".".join(str(part) for part in (*loc[:2], *loc[3:])), SOURCE_TEMPLATES[loc[2]]
    return ".".join(str(part) for part in loc) or "<root>", "config/config.yaml"


def format_error(error: dict[str, Any]) -> str:
    """One line of a :class:`ConfigError`: the config key of a pydantic error, what is wrong, the value."""
    path, template = _key_and_template(tuple(error["loc"]))
    if error["type"] == "extra_forbidden":
        return f"config key '{path}': unknown key (check the spelling against {template})"
    if error["type"] == "missing":
        return f"config key '{path}': missing (every key of {template} is required)"
    if template != "config/config.yaml":
        return f"config key '{path}': {error['msg']} (got {error['input']!r}; see {template})"
    value = error["input"]
    if isinstance(value, dict):  # a whole section: the message names what is wrong in it
        return f"config key '{path}': {error['msg']}"
    return f"config key '{path}': {error['msg']} (got {value!r})"


def validate_subset(section: type[Section], values: dict[str, Any]) -> Section:
    """Some keys of a config section validated with that section's field types and ranges.

    A rule's params carry only the keys its job reads (so that changing another
    key reruns nothing); the result has exactly the attributes in ``values``.
    Checks across keys of the whole section ran when the config was validated.
    """
    unknown = sorted(set(values) - set(section.model_fields))
    if unknown:
        raise ConfigError(f"{section.__name__} has no keys {unknown}")
    fields = {key: (section.model_fields[key].annotation, section.model_fields[key]) for key in values}
    subset = create_model(f"{section.__name__}Subset", __base__=Section, **fields)
    try:
        return subset.model_validate(values)
    except ValidationError as exc:
        lines = [format_error(e) for e in exc.errors(include_url=False)]
        raise ConfigError("invalid configuration:\n  " + "\n  ".join(lines)) from None
