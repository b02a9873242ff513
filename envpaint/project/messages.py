"""Error text: one readable line per problem, naming the field.

``describe`` turns a jsonschema error into ``strokes[2].radius: must be > 0 (got -1)``;
``field_path`` writes a location in the document, ``show`` a value, both kept short.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

import jsonschema

_TYPE_NAMES = {
    "object": "an object", "array": "a list", "number": "a number", "integer": "an integer",
    "string": "a string", "boolean": "true or false", "null": "null",
}
_COMPARISONS = {
    "minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<",
}


def describe(error: jsonschema.ValidationError) -> str:
    """One readable line for a jsonschema error: ``field.path: what is wrong``."""
    where = tuple(error.absolute_path)
    kind, expected, got = error.validator, error.validator_value, error.instance
    if kind == "required":
        missing = next(k for k in expected if k not in got)
        return f"{field_path((*where, missing))}: required field is missing"
    if kind == "additionalProperties":
        known = list(error.schema.get("properties", {}))
        extra = next(k for k in got if k not in known)
        return f"{field_path((*where, extra))}: unknown field (known: {', '.join(known)})"
    if kind == "type":
        names = [expected] if isinstance(expected, str) else expected
        wanted = " or ".join(_TYPE_NAMES.get(n, n) for n in names)
        return f"{field_path(where)}: must be {wanted} (got {show(got)})"
    if kind == "enum":
        options = ", ".join(show(v) for v in expected)
        return f"{field_path(where)}: must be one of {options} (got {show(got)})"
    if kind == "const":
        return f"{field_path(where)}: must be {show(expected)} (got {show(got)})"
    if kind in _COMPARISONS:
        return f"{field_path(where)}: must be {_COMPARISONS[kind]} {expected} (got {show(got)})"
    if kind in ("minItems", "maxItems"):
        lo, hi = error.schema.get("minItems"), error.schema.get("maxItems")
        if lo == hi:
            bound = f"exactly {lo}"
        else:
            bound = f"at least {lo}" if kind == "minItems" else f"at most {hi}"
        n = int(lo if kind == "minItems" else hi)
        return (f"{field_path(where)}: must have {bound} item{'s' * (n != 1)} "
                f"(got {len(got)})")
    if kind == "minLength":
        return f"{field_path(where)}: must not be empty"
    return f"{field_path(where)}: {error.message}"


def field_path(where: Iterable[Any]) -> str:
    """``("strokes", 2, "radius")`` -> ``strokes[2].radius``."""
    out = ""
    for part in where:
        if isinstance(part, int):
            out += f"[{part}]"
        elif part.isidentifier():
            out += f".{part}" if out else part
        else:
            out += f"[{json.dumps(part)}]"
    return out or "(top level)"


def show(value: Any) -> str:
    if isinstance(value, dict):
        return "an object"
    if isinstance(value, list):
        return "a list"
    try:
        text = json.dumps(value, ensure_ascii=False)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 40 else text[:39] + "…"

