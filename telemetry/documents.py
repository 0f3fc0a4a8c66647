"""Strict JSON documents: parsing, shared field types and one-line error messages.

Used by the scenario and mission formats. A document is parsed with `loads_json` (NaN and
Infinity literals become floats that the models then reject with their key path; duplicate
keys are rejected), validated by a `StrictModel` (unknown keys, wrong types and non-finite
numbers rejected, no str -> float coercion), and a pydantic `ValidationError` becomes ONE line
naming the key path and the problem through `describe_validation_error`.
"""

from __future__ import annotations

import json
import math
from typing import Annotated, Any, Literal

import annotated_types
from pydantic import AfterValidator, BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, ValidationInfo
from pydantic_core import PydanticCustomError

from control.guidance import GuidanceConfig

MAX_WAYPOINTS = 1000
"""Default size guard for a waypoint list; override with the validation context
`{"max_waypoints": n}`."""


class StrictModel(BaseModel):
    """Immutable model: unknown keys, wrong types and NaN/infinite numbers are rejected."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


def rule_error(path: str, problem: str) -> PydanticCustomError:
    """An error for a rule spanning several fields, to raise from a model validator."""
    return PydanticCustomError("rule", "{path}: {problem}", {"path": path, "problem": problem})


def _reject_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    obj = dict(pairs)
    if len(obj) != len(pairs):
        keys = [key for key, _ in pairs]
        raise ValueError(f"duplicate key {next(k for k in keys if keys.count(k) > 1)!r}")
    return obj


MAX_INT_DIGITS = 19
"""Longer integer literals are read as floats (so 10**400 is an infinite number the models
reject by its key, not an overflow deep inside a conversion)."""


def _int_or_float(literal: str) -> int | float:
    return int(literal) if len(literal.lstrip("-")) <= MAX_INT_DIGITS else float(literal)


def loads_json(text: str | bytes) -> Any:
    """Parse JSON; a syntax error raises ValueError('line L column C: problem')."""
    try:
        return json.loads(text, parse_constant=float, parse_int=_int_or_float,
                          object_pairs_hook=_reject_duplicate_keys)
    except json.JSONDecodeError as exc:
        raise ValueError(f"line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    except UnicodeDecodeError as exc:
        raise ValueError(f"not UTF-8 text: {exc.reason} at byte {exc.start}") from None
    except RecursionError:
        raise ValueError("lists or objects nested too deeply") from None


def describe_value(value: Any) -> str:
    """How a JSON value is named in an error message."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return f"string {value[:40]!r}" + ("..." if len(value) > 40 else "")
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


def format_path(loc: tuple[int | str, ...]) -> str:
    """('phases', 1, 'thrust_n') -> 'phases[1].thrust_n'."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


_EXPECTED_TYPE = {
    "float_type": "a number", "int_type": "an integer", "string_type": "a string",
    "bool_type": "true or false", "list_type": "a list", "dict_type": "an object",
    "model_type": "an object", "model_attributes_type": "an object",
}
_BOUND_SIGN = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
               "less_than_equal": "<="}


def _problem(err: Any) -> str:
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    if kind in ("missing", "union_tag_not_found"):
        return "is required"
    if kind == "extra_forbidden":
        return "unknown key"
    if kind in _EXPECTED_TYPE:
        return f"must be {_EXPECTED_TYPE[kind]}, got {describe_value(value)}"
    if kind == "finite_number":
        return f"must be a finite number, got {describe_value(value)}"
    if kind in _BOUND_SIGN:
        bound = next(iter(ctx.values()))
        return f"must be {_BOUND_SIGN[kind]} {bound:g}, got {describe_value(value)}"
    if kind == "too_short":
        return f"must have at least {ctx['min_length']} item(s), got {ctx['actual_length']}"
    if kind == "too_long":
        return f"must have at most {ctx['max_length']} item(s), got {ctx['actual_length']}"
    if kind == "string_too_short":
        return f"must have at least {ctx['min_length']} character(s)"
    if kind == "string_too_long":
        return f"must have at most {ctx['max_length']} characters, got {len(value)}"
    if kind == "literal_error":
        return f"must be one of {ctx['expected']}, got {describe_value(value)}"
    if kind == "union_tag_invalid":
        return f"must be one of {ctx['expected_tags']}, got {describe_value(ctx['tag'])}"
    if kind == "value_error":
        return str(ctx.get("error", err["msg"]))
    return str(err["msg"])


def describe_validation_error(exc: ValidationError, union_tags: frozenset[str] = frozenset()
                              ) -> str:
    """The first problem of `exc` as one line: 'key.path: problem'.

    `union_tags` are the tag values of tagged unions in the model (e.g. the phase modes);
    pydantic puts the tag into the location right after a list index, and it is left out.
    """
    err = exc.errors(include_url=False)[0]
    if err["type"] == "rule":
        return err["msg"]
    loc: list[Any] = []
    for part in err["loc"]:
        if part == "[key]":  # a dict key that failed its own validation
            continue
        if part in union_tags and loc and isinstance(loc[-1], int):
            continue
        loc.append(part)
    if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
        loc.append(str(err["ctx"]["discriminator"]).strip("'"))
    return f"{format_path(tuple(loc)) or '(document)'}: {_problem(err)}"


def fixed_list(item: Any, n: int) -> Any:
    """A list of exactly `n` items ('expected 4 values, got 3'), so typed in the schema too."""

    def check(value: Any) -> Any:
        if isinstance(value, list) and len(value) != n:
            raise PydanticCustomError("wrong_length", "expected {n} values, got {got}",
                                      {"n": n, "got": len(value)})
        return value

    return Annotated[list[item], BeforeValidator(check), Field(min_length=n, max_length=n)]


def _check_waypoint_count(value: Any, info: ValidationInfo) -> Any:
    """Checked before the items, so a huge list is rejected without validating it."""
    if isinstance(value, list):
        limit = (info.context or {}).get("max_waypoints", MAX_WAYPOINTS)
        if len(value) < 2:
            raise PydanticCustomError("too_few", "expected at least 2 waypoints, got {got}",
                                      {"got": len(value)})
        if len(value) > limit:
            raise PydanticCustomError("too_many", "{got} waypoints, at most {limit} allowed",
                                      {"got": len(value), "limit": limit})
    return value


MAX_RANGE_M = 100_000.0
"""A waypoint's largest distance north or east of the origin (a local mission, not a voyage)."""
MAX_ALTITUDE_M = 10_000.0
"""A waypoint's largest height above the origin."""


def _check_above_ground(point: list[float]) -> list[float]:
    if point[2] > 0:
        raise PydanticCustomError(
            "below_ground", "D must be <= 0 (the ground is at the origin's height), got {d}",
            {"d": point[2]})
    if max(abs(point[0]), abs(point[1])) > MAX_RANGE_M or -point[2] > MAX_ALTITUDE_M:
        raise PydanticCustomError(
            "too_far", f"must be within {MAX_RANGE_M:g} m north and east of the origin and "
            f"{MAX_ALTITUDE_M:g} m above it, got {{point}}", {"point": point})
    return point


Waypoint = Annotated[fixed_list(float, 3), AfterValidator(_check_above_ground)]
"""[N, E, D] in metres, local NED about the origin, at or above the ground (D <= 0), within
MAX_RANGE_M and MAX_ALTITUDE_M of it."""

MIN_LEG_M = 0.001
"""Consecutive waypoints closer than this make a wayline without a direction."""


def _check_legs(points: list[list[float]]) -> list[list[float]]:
    for i in range(1, len(points)):
        if math.dist(points[i - 1], points[i]) < MIN_LEG_M:
            raise PydanticCustomError(
                "zero_leg", "waypoints {a} and {b} are the same point: a wayline needs a length",
                {"a": i - 1, "b": i})
    return points


Waypoints = Annotated[list[Waypoint], BeforeValidator(_check_waypoint_count), Field(min_length=2),
                      AfterValidator(_check_legs)]
"""At least 2 waypoints, at most the context's `max_waypoints` (default MAX_WAYPOINTS), no two
consecutive ones at the same point."""

PositiveFloat = Annotated[float, Field(gt=0)]
NonNegativeFloat = Annotated[float, Field(ge=0)]


def upper_bound(model: type[BaseModel], name: str) -> float:
    """The `le` bound of a model's field, so that a limit is written in one place."""
    return next(m.le for m in model.model_fields[name].metadata if isinstance(m, annotated_types.Le))


class GuidanceSettings(StrictModel):
    """How the high-level controller flies a waypoint list (sec 3.3), within the controller's
    limits (`control.guidance.GuidanceConfig`)."""

    guidance: Literal["dynamic", "ghost"] = "dynamic"
    u_d_mps: Annotated[float, Field(gt=0, le=upper_bound(GuidanceConfig, "u_d_mps"))] | None = None
    switch_radius_m: Annotated[float, Field(gt=0, le=upper_bound(GuidanceConfig, "switch_radius_m"))
                               ] | None = None
