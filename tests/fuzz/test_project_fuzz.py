"""Fuzzed project files: documents generated from the schema (valid ones, and near-valid
ones with a few fields corrupted), text tricks (duplicate keys, deep nesting, NaN and
huge literals) and raw garbage. Only ProjectError, naming the file, ever escapes; every
document that parses saves and re-parses to the same project."""

from __future__ import annotations

import copy
import json
import os
from pathlib import Path
from typing import Any

from hypothesis import given
from hypothesis import strategies as st

from envpaint.errors import ProjectError
from envpaint.project import (
    FORMAT,
    VERSION,
    Project,
    dump_project,
    parse_project,
    project_schema,
    resolve_path,
)
from tests.fuzz.support import CaseCounter, check_case, edits, fuzz_settings, mutate

SOURCE = "fuzz.json"
SCHEMA = project_schema()
PATHS = ["builtin:bunny", "builtin:teapot", "meshes/a.obj", "../a.obj", "../../etc/passwd",
         "/etc/passwd", "C:\\Windows\\a.obj", "C:/a.obj", "\\\\server\\share\\a.glb",
         "a/../../b.ply", "a/./b.glb", "~/a.obj", "a\0b.obj", "a\\b.obj", "\ud800.obj",
         "a" * 300, ".", "..", "/", "x.GLB", "brdfs/alum-bronze.binary", "sky.hdr"]
STRINGS = st.text(max_size=10) | st.sampled_from(PATHS)


# --- documents from the schema -------------------------------------------------------------


def _resolve(schema: Any) -> Any:
    while isinstance(schema, dict) and "$ref" in schema:
        target = SCHEMA
        for part in schema["$ref"].removeprefix("#/").split("/"):
            target = target[part]
        schema = {**target, **{k: v for k, v in schema.items() if k != "$ref"}}
    return schema


def _branches(schema: dict[str, Any]) -> list[dict[str, Any]]:
    """The object shapes of a schema whose allOf picks a sub-schema by a const field
    (``if: {properties: {type: {const: X}}}, then: ..., else: ...``): one per branch."""
    base = {k: v for k, v in schema.items() if k != "allOf"}
    shapes = []
    for rule in schema["allOf"]:
        (field, test), = rule["if"]["properties"].items()
        shapes.append(_merge(base, _resolve(rule["then"]), field, {"const": test["const"]}))
        if "else" in rule:
            others = [v for v in base["properties"][field]["enum"] if v != test["const"]]
            shapes.append(_merge(base, _resolve(rule["else"]), field, {"enum": others}))
    return shapes


def _merge(base: dict[str, Any], extra: dict[str, Any], field: str, rule: dict[str, Any]
           ) -> dict[str, Any]:
    props = dict(base.get("properties", {}))
    for key, sub in extra.get("properties", {}).items():
        if sub is not True or key not in props:
            props[key] = sub
    props[field] = rule
    required = {*base.get("required", []), *extra.get("required", [])}
    if "const" in rule:
        required.add(field)
    else:
        required.discard(field)
    rest = {k: v for k, v in extra.items() if k not in ("properties", "required", "title")}
    return {**base, **rest, "properties": props, "required": sorted(required)}


def from_schema(schema: Any, depth: int = 0) -> st.SearchStrategy[Any]:
    schema = _resolve(schema)
    if schema is True or schema == {}:
        return st.none() | st.booleans() | st.floats(allow_nan=False) | STRINGS
    if "const" in schema:
        return st.just(schema["const"])
    if "enum" in schema:
        return st.sampled_from(schema["enum"])
    kind = schema.get("type")
    if isinstance(kind, list):  # e.g. ["array", "null"]
        return st.one_of([from_schema({**schema, "type": k}, depth) for k in kind])
    if kind == "object":
        shapes = _branches(schema) if schema.get("allOf") else [schema]
        return st.one_of([_object(shape, depth) for shape in shapes])
    if kind == "array":
        lo = schema.get("minItems", 0)
        hi = schema.get("maxItems", lo + 3)
        return st.lists(from_schema(schema.get("items", True), depth + 1), min_size=lo,
                        max_size=hi)
    if kind == "number":
        return _numbers(schema)
    if kind == "integer":
        return st.integers(schema.get("minimum", -(2**40)), schema.get("maximum", 2**40))
    if kind == "string":
        return st.text(min_size=schema.get("minLength", 0), max_size=10) | st.sampled_from(
            PATHS)
    if kind == "boolean":
        return st.booleans()
    if kind == "null":
        return st.none()
    raise AssertionError(f"the fuzzer does not know this schema: {schema}")


def _object(shape: dict[str, Any], depth: int) -> st.SearchStrategy[dict[str, Any]]:
    if shape.get("allOf"):
        return from_schema({**shape, "type": "object"}, depth)
    props = shape.get("properties", {})
    required = set(shape.get("required", []))
    return st.fixed_dictionaries(
        {k: from_schema(v, depth + 1) for k, v in props.items() if k in required},
        optional={k: from_schema(v, depth + 1) for k, v in props.items()
                  if k not in required and v is not True})


def _numbers(schema: dict[str, Any]) -> st.SearchStrategy[float]:
    lo = schema.get("minimum", schema.get("exclusiveMinimum"))
    hi = schema.get("maximum", schema.get("exclusiveMaximum"))
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False,
                     exclude_min="exclusiveMinimum" in schema,
                     exclude_max="exclusiveMaximum" in schema)


DOCUMENTS = from_schema(SCHEMA)


# --- corruptions -------------------------------------------------------------------------

WEIRD = st.one_of(
    st.none(), st.booleans(), st.integers(), st.floats(), STRINGS,
    st.sampled_from([10**400, -(10**400), 2**1024, 1e308, -1e308, 5e-324, 0, -0.0, [], {},
                     float("nan"), float("inf"), -float("inf"), [[[[[]]]]], {"": {}}]),
    st.lists(st.floats(), max_size=17), st.dictionaries(STRINGS, st.integers(), max_size=3),
)


def _slots(doc: Any, where: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [where]
    if isinstance(doc, dict):
        for key, value in doc.items():
            out += _slots(value, (*where, key))
    elif isinstance(doc, list):
        for i, value in enumerate(doc):
            out += _slots(value, (*where, i))
    return out


def corrupt(doc: Any, data: st.DataObject) -> Any:
    """``doc`` (a copy) with one to three values replaced, deleted or added. Values drawn
    are copied too: sampled lists and dicts are shared between cases."""
    doc = copy.deepcopy(doc)
    for _ in range(data.draw(st.integers(1, 3))):
        slots = _slots(doc)
        where = data.draw(st.sampled_from(slots))
        action = data.draw(st.sampled_from(["replace", "delete", "add"]))
        if not where:
            doc = copy.deepcopy(data.draw(WEIRD)) if action == "replace" else doc
            continue
        parent = doc
        for part in where[:-1]:
            parent = parent[part]
        key = where[-1]
        if action == "replace":
            parent[key] = copy.deepcopy(data.draw(WEIRD))
        elif action == "delete":
            del parent[key]
        elif isinstance(parent, dict):
            parent[data.draw(STRINGS)] = copy.deepcopy(data.draw(WEIRD))
        else:
            parent.insert(key, copy.deepcopy(data.draw(WEIRD)))
    return doc


def document(doc: dict[str, Any]) -> dict[str, Any]:
    return {"format": FORMAT, "version": VERSION, **doc}


# --- the checks --------------------------------------------------------------------------


def round_trips(project: Project) -> None:
    again = parse_project(dump_project(project))
    assert again == project


def parse(text: str | bytes, cases: CaseCounter) -> None:
    check_case(lambda: parse_project(text, SOURCE), ProjectError, SOURCE, cases, "project",
               valid=round_trips)


@fuzz_settings(150)
@given(doc=DOCUMENTS)
def test_documents_from_the_schema(cases: CaseCounter, doc: dict[str, Any]) -> None:
    parse(json.dumps(document(doc)), cases)


@fuzz_settings(250)
@given(doc=DOCUMENTS, data=st.data())
def test_near_valid_documents(cases: CaseCounter, doc: dict[str, Any],
                              data: st.DataObject) -> None:
    parse(json.dumps(corrupt(document(doc), data), allow_nan=True), cases)


@fuzz_settings(100)
@given(doc=DOCUMENTS, data=st.data(), trick=st.sampled_from(
    ["duplicate", "deep", "nan", "huge", "bom", "utf16", "mutate"]), changes=edits)
def test_text_tricks(cases: CaseCounter, doc: dict[str, Any], data: st.DataObject,
                     trick: str, changes: list) -> None:
    text = json.dumps(document(doc))
    if trick == "duplicate":  # a key given twice, at some object's start
        starts = [i for i, c in enumerate(text) if c == "{"]
        at = data.draw(st.sampled_from(starts)) + 1
        key = data.draw(st.sampled_from(["format", "strokes", "id", "type", "alpha", "x"]))
        text = f'{text[:at]}"{key}": 1, "{key}": 2{", " if text[at] != "}" else ""}{text[at:]}'
    elif trick == "deep":
        depth = data.draw(st.sampled_from([100, 1000, 10_000, 100_000]))
        text = text.replace('"strokes": [', '"strokes": [' + "[" * depth + "]" * depth + ", ", 1)
        if '"strokes"' not in text:
            text = text[:-1] + ', "x": ' + "[" * depth + "]" * depth + "}"
    elif trick in ("nan", "huge"):
        numbers = [i for i, c in enumerate(text) if c.isdigit() and text[i - 1] in " [-"]
        if numbers:
            at = data.draw(st.sampled_from(numbers))
            end = at
            while end < len(text) and text[end] in "0123456789.eE+-":
                end += 1
            literal = data.draw(st.sampled_from(
                ["NaN", "Infinity", "-Infinity"] if trick == "nan"
                else ["1e400", "9" * 400, "9" * 5000, "-1e309", "1" + "0" * 310 + ".5"]))
            text = text[:at] + literal + text[end:]
    if trick == "bom":
        parse(b"\xef\xbb\xbf" + text.encode(), cases)
    elif trick == "utf16":
        parse(text.encode("utf-16"), cases)
    elif trick == "mutate":
        parse(mutate(text.encode(), changes), cases)
    else:
        parse(text, cases)


@fuzz_settings(100)
@given(data=st.binary(max_size=300) | st.text(max_size=100).map(str.encode))
def test_garbage(cases: CaseCounter, data: bytes) -> None:
    parse(data, cases)


@fuzz_settings(150)
@given(relative=st.sampled_from(PATHS) | st.text(st.sampled_from("./\\a:~\0é"), max_size=12)
       | st.lists(st.sampled_from(["..", ".", "a", "b", "", "link", "~", "c:"]),
                  max_size=6).map("/".join))
def test_paths_never_leave_the_project_folder(cases: CaseCounter, tmp_path_factory: Any,
                                              relative: str) -> None:
    base = Path(tmp_path_factory.getbasetemp()) / "fuzz-paths" / "project"
    (base / "a").mkdir(parents=True, exist_ok=True)
    if not (base / "link").exists():
        os.symlink("..", base / "link")  # a symlink out of the folder
    project = Project(scene=Project.default().scene, path=base / SOURCE)

    def inside(real: Path) -> None:
        assert real.is_relative_to(os.path.realpath(base)), real

    check_case(lambda: resolve_path(project, relative), ProjectError, str(base / SOURCE),
               cases, "paths", valid=inside)
