"""Project files: schema/dataclass agreement, round trips, bad input, atomic saves, paths."""

from __future__ import annotations

import copy
import dataclasses
import inspect
import json
import os
import re
from importlib import resources
from pathlib import Path
from typing import Any

import jsonschema
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import envpaint.project as mod
from envpaint.errors import ProjectError
from envpaint.project import (
    CameraSpec,
    CompositeSpec,
    GroundSpec,
    LightingSpec,
    LightSpec,
    MaterialSpec,
    ObjectSpec,
    PriorSpec,
    Project,
    SceneSpec,
    SolverSpec,
    StrokeSpec,
    ViewSpec,
    codec,
    dump_project,
    load_project,
    parse_project,
    resolve_path,
    save_project,
)

SPEC_CLASSES = [
    Project, SceneSpec, ObjectSpec, MaterialSpec, GroundSpec, CameraSpec,
    LightingSpec, PriorSpec, SolverSpec, StrokeSpec, CompositeSpec, ViewSpec, LightSpec,
]


def published_schema() -> dict[str, Any]:
    """The schema as installed with the package (not the module's cached copy)."""
    path = resources.files("envpaint").joinpath("schema/project.schema.json")
    return json.loads(path.read_text("utf-8"))


def stroke(i: int = 0, **changes: Any) -> StrokeSpec:
    base = StrokeSpec(
        id=f"s{i}", brush="diffuse", color=(1.0, 0.5, 0.25),
        points=((0.0, 0.5, 0.1), (0.01, 0.5, 0.1)), radius=0.05, eye=(0.0, 1.2, 3.2),
    )
    return dataclasses.replace(base, **changes)


# objects 3.. of full_project(): one per material type added after lambert and ggx
MATERIAL_OBJECTS = (
    ObjectSpec("phong", "builtin:bunny",
               MaterialSpec.phong((0.3, 0.3, 0.3), 40.0, (0.5, 0.4, 0.3))),
    ObjectSpec("blinn", "builtin:bunny", MaterialSpec.blinn_phong((0.2, 0.25, 0.3), 120.0)),
    ObjectSpec("ward", "builtin:bunny",
               MaterialSpec.ward((0.4, 0.4, 0.4), 0.15, (0.6, 0.1, 0.1))),
    ObjectSpec("merl", "builtin:bunny", MaterialSpec.merl("brdfs/alum-bronze.binary")),
    ObjectSpec("preset", "builtin:bunny", MaterialSpec.preset("gold-paint")),
    ObjectSpec("plastic", "builtin:bunny", MaterialSpec.roughplastic(0.1, (0.2, 0.4, 0.6), 1.6)),
    ObjectSpec("duck", "meshes/duck.glb", MaterialSpec.gltf()),
    ObjectSpec("box", "meshes/Box.GLTF", MaterialSpec.gltf()),
)


def full_project() -> Project:
    """A project that uses every feature of the format."""
    scene = SceneSpec(
        objects=(
            ObjectSpec("bunny", "builtin:bunny"),
            ObjectSpec("teapot", "meshes/teapot.obj", MaterialSpec.ggx_dielectric(0.2, ior=1.45),
                       transform=(2.0, 0, 0, 1, 0, 2, 0, 0, 0, 0, 2, -1, 0, 0, 0, 1)),
            ObjectSpec("ring", "meshes/ring.ply", MaterialSpec.ggx_metal(0.05, (0.95, 0.64, 0.54))),
            *MATERIAL_OBJECTS,
        ),
        ground=GroundSpec(size=4.0, resolution=33, albedo=(0.5, 0.4, 0.3)),
    )
    lighting = LightingSpec(
        basis=642, samples=512, rotation=(0.1, -0.2, 3.0),
        prior=PriorSpec.hdri("hdri/studio.exr", "blender"),
        solver=SolverSpec("paper", 1e-4, 0.0),
        lights=(LightSpec("key", "Key", False, "strip", (0.6, 0.0, 0.8), 0.4, 0.2, 0.3, 0.05,
                          (1.0, 0.9, 0.8), 20.0), LightSpec("rim", hidden=True)),
    )
    strokes = (stroke(0), stroke(1, brush="specular", color=(12.0, 11.0, 9.5), hidden=True,
                                 rotation=(0.0, 0.5, 0.0)), stroke(2))
    camera = CameraSpec((1.0, 2.0, 3.0), (0.0, 0.5, 0.0), (0.0, 1.0, 0.0), 35.0, 640, 480)
    return Project(scene, camera, lighting, strokes)


def doc_of(project: Project) -> dict[str, Any]:
    return json.loads(dump_project(project))


def parse_doc(doc: Any, source: str | None = "project.json") -> Project:
    return parse_project(json.dumps(doc), source)


# ----------------------------------------------------------------------------- schema


def test_schema_is_valid_draft_2020_12() -> None:
    schema = published_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)


def test_default_project_validates_against_published_schema() -> None:
    jsonschema.Draft202012Validator(published_schema()).validate(doc_of(Project.default()))
    jsonschema.Draft202012Validator(published_schema()).validate(doc_of(full_project()))


def titled_properties(schema: dict[str, Any]) -> dict[str, set[str]]:
    """title -> union of property names over every sub-schema with that title."""
    out: dict[str, set[str]] = {}
    stack: list[Any] = [schema]
    while stack:
        node = stack.pop()
        if isinstance(node, dict):
            if "title" in node:
                out.setdefault(node["title"], set()).update(node.get("properties", {}))
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)
    return out


def test_schema_and_dataclasses_agree() -> None:
    titled = titled_properties(published_schema())
    assert set(titled) == {cls.__name__ for cls in SPEC_CLASSES}
    for cls in SPEC_CLASSES:
        names = {f.name for f in dataclasses.fields(cls)}
        if cls is Project:
            names = names - {"path"} | {"format", "version"}
        assert names == titled[cls.__name__], cls.__name__


def test_schema_defaults_match_dataclass_defaults() -> None:
    defs = published_schema()["$defs"]

    def default_of(prop: Any) -> Any:
        if isinstance(prop, dict) and "$ref" in prop and "default" not in prop:
            prop = defs[prop["$ref"].split("/")[-1]]
        return prop.get("default", ...) if isinstance(prop, dict) else ...

    cases = [("camera", CameraSpec()), ("ground", GroundSpec()), ("solver", SolverSpec()),
             ("lighting", LightingSpec()), ("stroke", stroke()), ("light", LightSpec("a")),
             ("materialLambert", MaterialSpec.lambert()),
             ("materialGgx", MaterialSpec.ggx_dielectric(0.5)),
             ("materialGgxDielectric", MaterialSpec.ggx_dielectric(0.5)),
             ("materialPhong", MaterialSpec.phong((0.1,) * 3, 10.0)),
             ("materialBlinnPhong", MaterialSpec.blinn_phong((0.1,) * 3, 10.0)),
             ("materialWard", MaterialSpec.ward((0.1,) * 3, 0.2)),
             ("materialMerl", MaterialSpec.merl("a.binary")),
             ("materialPreset", MaterialSpec.preset("plastic")),
             ("materialRoughplastic", MaterialSpec.roughplastic(0.1)),
             ("materialPrincipled", MaterialSpec.principled()),
             ("materialGltf", MaterialSpec.gltf()),
             ("priorConstant", PriorSpec.constant()), ("priorHdri", PriorSpec.hdri("a.exr")),
             ("view", ViewSpec())]
    checked = []
    for name, instance in cases:
        for key, prop in defs[name]["properties"].items():
            if (default := default_of(prop)) is not ...:
                assert codec.jsonable(getattr(instance, key)) == default, (name, key)
                checked.append(f"{name}.{key}")
    # all the schema's defaults (solver.kappa has none: it depends on the mode, nor
    # light.aspect: it depends on the shape)
    assert len(checked) == 46, checked
    assert MaterialSpec.lambert() == codec._material(defs["material"]["default"])
    assert PriorSpec() == codec._prior(defs["prior"]["default"])


def material_dispatch() -> dict[str, str]:
    """type -> name of the $defs entry that the material schema's allOf sends it to."""
    out = {}
    for rule in published_schema()["$defs"]["material"]["allOf"]:
        out[rule["if"]["properties"]["type"]["const"]] = rule["then"]["$ref"].split("/")[-1]
    return out


def test_material_schema_enum_lists_every_type() -> None:
    enum = published_schema()["$defs"]["material"]["properties"]["type"]["enum"]
    assert enum == list(mod.MATERIAL_TYPES)
    assert list(material_dispatch()) == enum  # each type has one rule, in the enum's order
    assert set(codec._MATERIAL_CONSTRUCTORS) == set(enum) - {"ggx"}


def test_material_preset_names_agree() -> None:
    defs = published_schema()["$defs"]
    assert defs["materialPreset"]["properties"]["name"]["enum"] == list(mod.MATERIAL_PRESETS)


def test_max_antialias_is_the_schemas() -> None:
    assert published_schema()["$defs"]["composite"]["properties"]["antialias"]["maximum"] == \
        mod.MAX_ANTIALIAS


def test_composite_settings_are_checked_once_in_the_project() -> None:
    """A project's composite goes through the schema and the beyond-schema checks, with
    the same messages as the settings on their own (composite_from_json)."""
    base = doc_of(Project.default())
    for bad, message in [({"plate": "a.png", "fov_y": 0}, "composite.fov_y: must be > 0"),
                         ({"plate": "a.png", "tilt": 5, "horizon": 0.4}, "not both"),
                         ({"plate": "a\\b.png"}, "composite.plate: must use '/'")]:
        with pytest.raises(ProjectError, match=message):
            parse_doc({**base, "composite": bad})
        with pytest.raises(ProjectError, match=message):
            mod.composite_from_json(bad, "project.json")
    spec = mod.composite_from_json({"plate": "a.png", "antialias": 3.0, "eye": [0, 1, 2]})
    assert spec == CompositeSpec("a.png", eye=(0.0, 1.0, 2.0), antialias=3)
    assert type(spec.antialias) is int


GGX_CONSTRUCTORS: list[Any] = [MaterialSpec.ggx_dielectric, MaterialSpec.ggx_metal]


def test_each_material_type_schema_matches_its_constructor() -> None:
    """Per type: the schema's fields are the constructor's parameters plus "type", the
    required ones are those without a default, and the const is the type."""
    defs = published_schema()["$defs"]
    for kind, name in material_dispatch().items():
        if kind == "ggx":
            continue  # split by kind: checked below
        schema, constructor = defs[name], codec._MATERIAL_CONSTRUCTORS[kind]
        params = inspect.signature(constructor).parameters
        assert set(schema["properties"]) == {"type", *params}, kind
        assert schema["properties"]["type"] == {"const": kind}
        assert schema["additionalProperties"] is False, kind
        needed = {p for p, v in params.items() if v.default is inspect.Parameter.empty}
        assert set(schema.get("required", [])) == needed, kind
        assert schema["title"] == "MaterialSpec"
    shared = set(defs["materialGgx"]["properties"])
    for sub, ggx in zip(["materialGgxDielectric", "materialGgxMetal"], GGX_CONSTRUCTORS,
                        strict=True):
        assert set(defs[sub]["properties"]) == shared | set(inspect.signature(ggx).parameters)


def test_each_material_constructor_sets_only_its_types_fields() -> None:
    """A constructor's non-None fields are exactly what its type's schema allows."""
    defs = published_schema()["$defs"]
    dispatch = material_dispatch()
    for obj in MATERIAL_OBJECTS:
        m = obj.material
        used = {f.name for f in dataclasses.fields(m) if getattr(m, f.name) is not None}
        assert used == set(defs[dispatch[m.type]]["properties"]), m.type


def test_phong_and_blinn_phong_schemas_differ_only_in_type() -> None:
    defs = copy.deepcopy(published_schema()["$defs"])
    phong, blinn = defs["materialPhong"], defs["materialBlinnPhong"]
    for d in (phong, blinn):
        del d["properties"]["type"], d["description"]
    assert phong == blinn


def test_project_schema_is_the_published_one_and_a_copy() -> None:
    schema = mod.project_schema()
    assert schema == published_schema()
    schema["$defs"].clear()
    assert mod.project_schema() == published_schema()


DOCS = Path(__file__).resolve().parents[2] / "docs" / "project-format.md"


def json_blocks(markdown: str) -> list[str]:
    """The bodies of the ```json blocks (```json example too) of a markdown text."""
    return re.findall(r"^```json[^\n]*\n(.*?)^```", markdown, re.M | re.S)


@pytest.mark.skipif(not DOCS.exists(), reason="docs not in this checkout")
def test_documented_example_parses() -> None:
    text = DOCS.read_text("utf-8")
    example = json_blocks(text)[0]
    p = parse_project(example, "docs example")
    assert p.scene.objects[1].material == MaterialSpec.ggx_metal(0.05, (0.95, 0.64, 0.54))
    assert p.strokes[0].brush == "specular"
    assert parse_project('{"format": "envpaint-project", "version": 1}') == Project.default()


@pytest.mark.skipif(not DOCS.exists(), reason="docs not in this checkout")
def test_documented_material_example_parses() -> None:
    blocks = json_blocks(DOCS.read_text("utf-8"))
    assert len(blocks) == 2
    p = parse_project(blocks[1], "docs material example")
    types = [o.material.type for o in p.scene.objects]
    assert sorted(types) == sorted(set(mod.MATERIAL_TYPES) - {"lambert", "ggx"})
    assert p.scene.objects[1].material == MaterialSpec.blinn_phong((0.2, 0.2, 0.2), 120.0)


# ----------------------------------------------------------------------------- round trips


def test_minimal_file_is_the_default_project() -> None:
    assert parse_project('{"format": "envpaint-project", "version": 1}') == Project.default()


def test_default_project_contents() -> None:
    p = Project.default()
    assert p.scene.objects == (ObjectSpec("bunny", "builtin:bunny", MaterialSpec.lambert()),)
    assert p.scene.objects[0].material.albedo == (0.8, 0.8, 0.8)
    assert p.scene.ground == GroundSpec(6.0, 101, (0.8, 0.8, 0.8))
    assert p.camera == CameraSpec((0, 1.2, 3.2), (0, 0.45, 0), (0, 1, 0), 40, 960, 720)
    assert p.lighting == LightingSpec(162, 256, (0, 0, 0), PriorSpec.constant((0.5,) * 3),
                                      SolverSpec("prior", None, 0.2))
    assert p.strokes == ()


@pytest.mark.parametrize("project", [Project.default(), full_project()], ids=["default", "full"])
def test_round_trip(project: Project) -> None:
    text = dump_project(project)
    again = parse_project(text)
    assert again == project
    assert dump_project(again) == text  # stable output


MATERIAL_JSON = [
    # (material, mesh, the JSON that dump_project writes for it)
    (MaterialSpec.phong((0.3, 0.2, 0.1), 40.0, (0.5, 0.4, 0.3)), "builtin:bunny",
     {"type": "phong", "albedo": [0.5, 0.4, 0.3], "specular": [0.3, 0.2, 0.1], "exponent": 40.0}),
    (MaterialSpec.blinn_phong((0.2, 0.2, 0.2), 120.0), "builtin:bunny",
     {"type": "blinn-phong", "albedo": [0.5, 0.5, 0.5], "specular": [0.2, 0.2, 0.2],
      "exponent": 120.0}),
    (MaterialSpec.ward((0.4, 0.4, 0.4), 0.15), "builtin:bunny",
     {"type": "ward", "albedo": [0.5, 0.5, 0.5], "alpha": 0.15, "specular": [0.4, 0.4, 0.4]}),
    (MaterialSpec.merl("brdfs/alum-bronze.binary"), "builtin:bunny",
     {"type": "merl", "path": "brdfs/alum-bronze.binary"}),
    (MaterialSpec.preset("aluminium-bronze"), "builtin:bunny",
     {"type": "preset", "name": "aluminium-bronze"}),
    (MaterialSpec.roughplastic(0.1), "builtin:bunny",
     {"type": "roughplastic", "albedo": [0.5, 0.5, 0.5], "alpha": 0.1, "ior": 1.49}),
    (MaterialSpec.principled((0.9, 0.5, 0.2), 1.0, 0.25), "builtin:bunny",
     {"type": "principled", "albedo": [0.9, 0.5, 0.2], "specular": 0.5, "metallic": 1.0,
      "roughness": 0.25}),
    (MaterialSpec.gltf(), "meshes/duck.glb", {"type": "gltf"}),
    (MaterialSpec.gltf(), "scenes/box.gltf", {"type": "gltf"}),
]


def with_material(material: MaterialSpec, mesh: str = "builtin:bunny") -> Project:
    return Project(SceneSpec((ObjectSpec("o", mesh, material),)))


@pytest.mark.parametrize(("material", "mesh", "expected"), MATERIAL_JSON,
                         ids=[f"{m.type}-{mesh}" for m, mesh, _ in MATERIAL_JSON])
def test_material_round_trip(material: MaterialSpec, mesh: str, expected: dict[str, Any]) -> None:
    project = with_material(material, mesh)
    text = dump_project(project)
    assert json.loads(text)["scene"]["objects"][0]["material"] == expected
    again = parse_project(text)
    assert again == project
    assert again.scene.objects[0].material.type == material.type
    assert dump_project(again) == text


@pytest.mark.parametrize(
    ("given", "expected"),
    [({"type": "phong", "specular": [0.2, 0.2, 0.2], "exponent": 10},
      MaterialSpec.phong((0.2, 0.2, 0.2), 10.0, (0.5, 0.5, 0.5))),
     ({"type": "blinn-phong", "specular": [0.2, 0.2, 0.2], "exponent": 10},
      MaterialSpec.blinn_phong((0.2, 0.2, 0.2), 10.0)),
     ({"type": "ward", "specular": [0.1, 0.2, 0.3], "alpha": 1},
      MaterialSpec.ward((0.1, 0.2, 0.3), 1.0)),
     ({"type": "roughplastic", "alpha": 0.3},
      MaterialSpec("roughplastic", albedo=(0.5, 0.5, 0.5), alpha=0.3, ior=1.49)),
     ({"type": "principled"}, MaterialSpec("principled", albedo=(0.5, 0.5, 0.5), metallic=0.0,
                                           roughness=0.5, specular=0.5)),
     ({"type": "gltf"}, MaterialSpec("gltf"))],
    ids=lambda v: v["type"] if isinstance(v, dict) else "",
)
def test_material_defaults(given: dict[str, Any], expected: MaterialSpec) -> None:
    mesh = "a.glb" if given["type"] == "gltf" else "builtin:bunny"
    doc = {"format": "envpaint-project", "version": 1,
           "scene": {"objects": [{"name": "o", "mesh": mesh, "material": given}]}}
    got = parse_doc(doc).scene.objects[0].material
    assert got == expected
    assert all(isinstance(x, float) for x in (got.exponent, got.alpha, got.ior) if x is not None)


def material_error(material: MaterialSpec, mesh: str = "builtin:bunny") -> str:
    with pytest.raises(ProjectError) as info:
        dump_project(with_material(material, mesh))
    return str(info.value)


@pytest.mark.parametrize("constructor", [MaterialSpec.phong, MaterialSpec.blinn_phong])
def test_energy_check_on_the_default_albedo(constructor: Any) -> None:
    doc = doc_of(with_material(constructor((0.2, 0.2, 0.2), 10.0)))
    del doc["scene"]["objects"][0]["material"]["albedo"]  # default 0.5
    doc["scene"]["objects"][0]["material"]["specular"] = [0.5, 0.6, 0.5]
    with pytest.raises(ProjectError, match=r"scene\.objects\[0\]\.material\.specular\[1\]: "
                       r"albedo\[1\] \+ specular\[1\] must be <= 1 .*\(got 0\.5 \+ 0\.6 = 1\.1\)"):
        parse_doc(doc)


def test_energy_check_allows_a_sum_of_exactly_one() -> None:
    pairs = [((0.5, 0.7, 0.1), (0.5, 0.3, 0.9)), ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
             ((1 / 3,) * 3, (2 / 3,) * 3)]
    for albedo, specular in pairs:
        for m in (MaterialSpec.phong(specular, 5.0, albedo),
                  MaterialSpec.ward(specular, 0.5, albedo)):
            assert parse_project(dump_project(with_material(m))).scene.objects[0].material == m
    over = MaterialSpec.ward((0.5, 0.5, 0.5 + 1e-6), 0.5, (0.5, 0.5, 0.5))
    assert "material.specular[2]: albedo[2] + specular[2] must be <= 1" in material_error(over)


def test_dump_refuses_bad_materials() -> None:
    """dump_project runs the same schema and hand checks, naming the field."""
    assert "material.type: \"gltf\" needs a .glb or .gltf mesh" in material_error(
        MaterialSpec.gltf(), "meshes/teapot.obj")
    assert "material.exponent: must be > 0 (got -1.0)" in material_error(
        MaterialSpec.phong((0.1, 0.1, 0.1), -1.0))
    assert "material.specular[0]: albedo[0] + specular[0]" in material_error(
        MaterialSpec.phong((0.9, 0.1, 0.1), 2.0))
    assert "material.path: must use '/'" in material_error(MaterialSpec.merl("a\\b.binary"))
    assert "material.name: must be one of" in material_error(MaterialSpec.preset("chrome"))
    assert "material.ior: must be > 1" in material_error(MaterialSpec.roughplastic(0.1, ior=0.9))
    assert "material.metallic: must be <= 1" in material_error(MaterialSpec.principled(metallic=2))
    assert "material.specular: must be a number (got a list)" in material_error(
        MaterialSpec("principled", specular=(0.5, 0.5, 0.5)))
    assert "material.alpha: unknown field" in material_error(
        MaterialSpec("principled", alpha=0.2))
    assert "material.exponent: unknown field" in material_error(
        MaterialSpec("ward", albedo=(0.1,) * 3, specular=(0.1,) * 3, alpha=0.1, exponent=3.0))
    assert "material.exponent: required field is missing" in material_error(
        MaterialSpec("phong", specular=(0.1,) * 3))


def test_merl_path_resolves_like_a_mesh_path(tmp_path: Path) -> None:
    """Syntax is checked at parse time; resolve_path applies the folder rules when loading."""
    (tmp_path / "brdfs").mkdir()
    project = dataclasses.replace(with_material(MaterialSpec.merl("brdfs/alum-bronze.binary")),
                                  path=tmp_path / "p.json")
    save_project(tmp_path / "p.json", project)
    loaded = load_project(tmp_path / "p.json")
    path = loaded.scene.objects[0].material.path
    assert path is not None
    assert resolve_path(loaded, path) == tmp_path.resolve() / "brdfs" / "alum-bronze.binary"
    for bad, message in [("../x.binary", "leaves the project folder"),
                         (str(tmp_path / "brdfs" / "a.binary"), "absolute paths are refused")]:
        escaping = parse_project(dump_project(with_material(MaterialSpec.merl(bad))), "p.json",
                                 base_dir=tmp_path)
        with pytest.raises(ProjectError, match=message):
            resolve_path(escaping, bad)


def test_absent_ground_and_null_ground_mean_no_ground() -> None:
    doc = doc_of(Project.default())
    doc["scene"]["ground"] = None
    assert parse_doc(doc).scene.ground is None
    del doc["scene"]["ground"]
    assert parse_doc(doc).scene.ground is None


def test_partial_sections_take_defaults() -> None:
    doc = {"format": "envpaint-project", "version": 1, "camera": {"fov_y": 30},
           "lighting": {"prior": {"type": "hdri", "path": "a.hdr"}, "solver": {"kappa": 0}},
           "strokes": [{"id": "a", "brush": "specular", "color": [2, 0, 0],
                        "points": [[0, 0, 0]], "radius": 1, "eye": [0, 0, 5]}]}
    p = parse_doc(doc)
    assert p.camera == CameraSpec(fov_y=30.0)
    assert p.lighting.prior == PriorSpec("hdri", None, "a.hdr", "mitsuba")
    assert p.lighting.solver == SolverSpec(kappa=0.0)
    assert p.strokes[0].rotation == (0.0, 0.0, 0.0) and p.strokes[0].hidden is False
    assert isinstance(p.strokes[0].radius, float)


finite = st.floats(-1e6, 1e6, allow_nan=False)
vec3 = st.tuples(finite, finite, finite)
unit = st.floats(0, 1)
hdr = st.floats(0, 1e4)
strokes_st = st.lists(
    st.builds(StrokeSpec, id=st.text(min_size=1, max_size=8),
              brush=st.sampled_from(["diffuse", "specular"]), color=st.tuples(hdr, hdr, hdr),
              points=st.lists(vec3, min_size=1, max_size=4).map(tuple),
              radius=st.floats(1e-6, 1e3), eye=vec3, rotation=vec3, hidden=st.booleans()),
    max_size=4, unique_by=lambda s: s.id,
).map(tuple)
rgb01 = st.tuples(unit, unit, unit)


@st.composite
def albedo_specular(draw: st.DrawFn) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """An (albedo, specular) pair that conserves energy: each channel sums to <= 1."""
    albedo = draw(rgb01)
    specular = tuple(draw(st.floats(0, 1)) * (1 - a) for a in albedo)
    return albedo, specular


def analytic(constructor: Any, shape: st.SearchStrategy[float]) -> st.SearchStrategy[Any]:
    return st.builds(lambda pair, x: constructor(pair[1], x, pair[0]), albedo_specular(), shape)


materials_st = st.one_of(
    st.builds(MaterialSpec.lambert, rgb01),
    st.builds(MaterialSpec.ggx_dielectric, st.floats(1e-4, 1), rgb01, st.floats(1.01, 4)),
    st.builds(MaterialSpec.ggx_metal, st.floats(1e-4, 1), rgb01),
    analytic(MaterialSpec.phong, st.floats(1e-3, 1e4)),
    analytic(MaterialSpec.blinn_phong, st.floats(1e-3, 1e4)),
    analytic(MaterialSpec.ward, st.floats(1e-4, 1)),
    st.builds(MaterialSpec.merl, st.just("brdfs/alum-bronze.binary")),
    st.builds(MaterialSpec.preset, st.sampled_from(mod.MATERIAL_PRESETS)),
    st.builds(MaterialSpec.roughplastic, st.floats(1e-4, 1), rgb01, st.floats(1.01, 4)),
    st.builds(MaterialSpec.principled, rgb01, st.floats(0, 1), st.floats(0, 1), st.floats(0, 1)),
    st.just(MaterialSpec.gltf()),
)


@given(strokes=strokes_st, material=materials_st, basis=st.sampled_from([162, 642, 2562]),
       rotation=vec3, prior=st.one_of(st.builds(PriorSpec.constant, st.tuples(hdr, hdr, hdr)),
                                     st.builds(PriorSpec.hdri, st.just("x/y.hdr"))))
def test_round_trip_property(strokes: tuple[StrokeSpec, ...], material: MaterialSpec, basis: int,
                             rotation: tuple[float, float, float], prior: PriorSpec) -> None:
    p = Project.default()
    mesh = "duck.glb" if material.type == "gltf" else "builtin:bunny"
    obj = dataclasses.replace(p.scene.objects[0], mesh=mesh, material=material)
    p = dataclasses.replace(
        p, scene=SceneSpec((obj,), None), strokes=strokes,
        lighting=LightingSpec(basis=basis, rotation=rotation, prior=prior))
    assert parse_project(dump_project(p)) == p


# ----------------------------------------------------------------------------- bad input


def set_at(doc: dict[str, Any], where: str, value: Any) -> None:
    """Set doc[a][b][2] = value for where 'a.b.2'; value ... deletes."""
    *parents, last = [int(k) if k.isdigit() else k for k in where.split(".")]
    node: Any = doc
    for key in parents:
        node = node[key]
    if value is ...:
        del node[last]
    else:
        node[last] = value


BAD = [
    # (where, value, field path and wording expected in the message)
    ("strokes.2.radius", -1, "strokes[2].radius: must be > 0 (got -1)"),
    ("strokes.2.radius", 0, "strokes[2].radius: must be > 0"),
    ("strokes.0.radius", "big", "strokes[0].radius: must be a number"),
    ("strokes.0.brush", "glossy", "strokes[0].brush: must be one of"),
    ("strokes.0.color.1", -0.1, "strokes[0].color[1]: must be >= 0"),
    ("strokes.0.color", [1, 1], "strokes[0].color: must have exactly 3 items (got 2)"),
    ("strokes.0.points", [], "strokes[0].points: must have at least 1 item (got 0)"),
    ("strokes.1.points.1", [0, 0], "strokes[1].points[1]: must have exactly 3 items"),
    ("strokes.0.eye", ..., "strokes[0].eye: required field is missing"),
    ("strokes.0.hidden", 1, "strokes[0].hidden: must be true or false"),
    ("strokes.0.id", "", "strokes[0].id: must not be empty"),
    ("strokes.1.id", "s0", "strokes[1].id: duplicate id"),
    ("strokes.0.size", 3, "strokes[0].size: unknown field"),
    ("strokes", {}, "strokes: must be a list"),
    ("extra", 1, "extra: unknown field"),
    ("camera.width", "960", "camera.width: must be an integer"),
    ("camera.width", 1.5, "camera.width: must be an integer"),
    ("camera.height", 0, "camera.height: must be >= 1"),
    ("camera.fov_y", 180, "camera.fov_y: must be < 180"),
    ("camera.eye", [0, 1], "camera.eye: must have exactly 3 items"),
    ("camera.target", [1.0, 2.0, 3.0], "camera.target: must differ from camera.eye"),
    ("camera.up", [0, 0, 0], "camera.up: must not be zero"),
    ("camera.up", [-2.0, -3.0, -6.0], "camera.up: must not be parallel"),
    ("camera", None, "camera: must be an object"),
    ("lighting.basis", 100, "lighting.basis: must be one of 162, 642, 2562 (got 100)"),
    ("lighting.samples", 8, "lighting.samples: must be >= 16"),
    ("lighting.rotation", [0, 0, "x"], "lighting.rotation[2]: must be a number"),
    ("lighting.prior.preset", "unity", "lighting.prior.preset: must be one of"),
    ("lighting.prior.path", ..., "lighting.prior.path: required field is missing"),
    ("lighting.prior.path", "C:\\hdri\\a.exr", "lighting.prior.path: must use '/'"),
    ("lighting.prior.type", "sky", "lighting.prior.type: must be one of"),
    ("lighting.prior.color", [1, 1, 1], "lighting.prior.color: unknown field"),
    ("lighting.solver.mode", "exact", "lighting.solver.mode: must be one of"),
    ("lighting.solver.kappa", -1, "lighting.solver.kappa: must be >= 0"),
    ("scene.ground.size", True, "scene.ground.size: must be a number"),
    ("scene.ground.resolution", 1, "scene.ground.resolution: must be >= 2"),
    ("scene.ground.albedo.0", 1.2, "scene.ground.albedo[0]: must be <= 1"),
    ("scene.objects.0.name", "teapot", "scene.objects[1].name: duplicate name"),
    ("scene.objects.0.mesh", "builtin:dragon", "scene.objects[0].mesh: unknown builtin mesh"),
    ("scene.objects.1.mesh", ..., "scene.objects[1].mesh: required field is missing"),
    ("scene.objects.1.transform", [1] * 15, "scene.objects[1].transform: must have exactly 16"),
    ("scene.objects.1.transform", [1, 0, 0, 0] * 4, "scene.objects[1].transform: must be affine"),
    ("scene.objects.1.transform", [0] * 15 + [1], "scene.objects[1].transform: must be invertible"),
    ("scene.objects.0.material.type", "cook-torrance",
     "scene.objects[0].material.type: must be one of"),
    ("scene.objects.0.material.alpha", 0.5, "scene.objects[0].material.alpha: unknown field"),
    ("scene.objects.1.material.alpha", ..., "scene.objects[1].material.alpha: required field"),
    ("scene.objects.1.material.alpha", 0, "scene.objects[1].material.alpha: must be > 0"),
    ("scene.objects.1.material.alpha", 1.5, "scene.objects[1].material.alpha: must be <= 1"),
    ("scene.objects.1.material.ior", 1.0, "scene.objects[1].material.ior: must be > 1"),
    ("scene.objects.1.material.f0", [1, 1, 1], "scene.objects[1].material.f0: unknown field"),
    ("scene.objects.1.material.kind", "glass", "scene.objects[1].material.kind: must be one of"),
    ("scene.objects.2.material.f0", ..., "scene.objects[2].material.f0: required field"),
    ("scene.objects.2.material.albedo", [1, 1, 1], "scene.objects[2].material.albedo: unknown"),
    # phong (object 3), blinn-phong (4), ward (5)
    ("scene.objects.3.material.exponent", -1,
     "scene.objects[3].material.exponent: must be > 0 (got -1)"),
    ("scene.objects.3.material.exponent", 0, "scene.objects[3].material.exponent: must be > 0"),
    ("scene.objects.3.material.exponent", "50",
     "scene.objects[3].material.exponent: must be a number"),
    ("scene.objects.3.material.exponent", ..., "scene.objects[3].material.exponent: required"),
    ("scene.objects.3.material.specular", ..., "scene.objects[3].material.specular: required"),
    ("scene.objects.3.material.specular.2", 1.5,
     "scene.objects[3].material.specular[2]: must be <= 1 (got 1.5)"),
    ("scene.objects.3.material.specular", [0.1, 0.1],
     "scene.objects[3].material.specular: must have exactly 3 items (got 2)"),
    ("scene.objects.3.material.albedo.1", -0.1,
     "scene.objects[3].material.albedo[1]: must be >= 0"),
    ("scene.objects.3.material.alpha", 0.5, "scene.objects[3].material.alpha: unknown field"),
    ("scene.objects.3.material.ior", 1.5, "scene.objects[3].material.ior: unknown field"),
    ("scene.objects.4.material.exponent", -1,
     "scene.objects[4].material.exponent: must be > 0 (got -1)"),
    ("scene.objects.4.material.specular", ..., "scene.objects[4].material.specular: required"),
    ("scene.objects.4.material.f0", [1, 1, 1], "scene.objects[4].material.f0: unknown field"),
    ("scene.objects.5.material.alpha", 0, "scene.objects[5].material.alpha: must be > 0 (got 0)"),
    ("scene.objects.5.material.alpha", 1.5, "scene.objects[5].material.alpha: must be <= 1"),
    ("scene.objects.5.material.alpha", ..., "scene.objects[5].material.alpha: required field"),
    ("scene.objects.5.material.specular", ..., "scene.objects[5].material.specular: required"),
    ("scene.objects.5.material.exponent", 5, "scene.objects[5].material.exponent: unknown field"),
    # energy: albedo + specular <= 1 per channel (a hand check)
    ("scene.objects.3.material.specular", [0.3, 0.7, 0.3],
     "scene.objects[3].material.specular[1]: albedo[1] + specular[1] must be <= 1 to conserve "
     "energy (got 0.4 + 0.7 = 1.1)"),
    ("scene.objects.4.material.specular", [0.6, 0.2, 0.3],
     "scene.objects[4].material.specular[0]: albedo[0] + specular[0] must be <= 1"),
    ("scene.objects.5.material.albedo", [0.5, 0.5, 0.7],
     "scene.objects[5].material.specular[2]: albedo[2] + specular[2] must be <= 1"),
    # merl (6)
    ("scene.objects.6.material.path", ..., "scene.objects[6].material.path: required field"),
    ("scene.objects.6.material.path", "", "scene.objects[6].material.path: must not be empty"),
    ("scene.objects.6.material.path", 3, "scene.objects[6].material.path: must be a string"),
    ("scene.objects.6.material.path", "brdfs\\a.binary",
     "scene.objects[6].material.path: must use '/' as the separator"),
    ("scene.objects.6.material.path", "brdfs/a\0.binary",
     "scene.objects[6].material.path: must not contain a NUL character"),
    ("scene.objects.6.material.albedo", [1, 1, 1],
     "scene.objects[6].material.albedo: unknown field (known: type, path)"),
    # preset (7)
    ("scene.objects.7.material.name", "chrome",
     'scene.objects[7].material.name: must be one of "plastic", "rough-metal", "gold-paint", '
     '"aluminium-bronze" (got "chrome")'),
    ("scene.objects.7.material.name", ..., "scene.objects[7].material.name: required field"),
    ("scene.objects.7.material.alpha", 0.1, "scene.objects[7].material.alpha: unknown field"),
    # roughplastic (8)
    ("scene.objects.8.material.alpha", 0, "scene.objects[8].material.alpha: must be > 0"),
    ("scene.objects.8.material.alpha", 2, "scene.objects[8].material.alpha: must be <= 1"),
    ("scene.objects.8.material.alpha", ..., "scene.objects[8].material.alpha: required field"),
    ("scene.objects.8.material.ior", 1, "scene.objects[8].material.ior: must be > 1 (got 1)"),
    ("scene.objects.8.material.albedo.0", 1.2, "scene.objects[8].material.albedo[0]: must be <="),
    ("scene.objects.8.material.specular", [1, 1, 1],
     "scene.objects[8].material.specular: unknown field"),
    ("scene.objects.8.material.kind", "dielectric", "scene.objects[8].material.kind: unknown"),
    # gltf (9, 10): no parameters, and only on a glTF/GLB mesh (a hand check)
    ("scene.objects.9.material.albedo", [1, 1, 1],
     "scene.objects[9].material.albedo: unknown field (known: type)"),
    ("scene.objects.1.material", {"type": "gltf"},
     'scene.objects[1].material.type: "gltf" needs a .glb or .gltf mesh, with the materials in '
     'it (the mesh is "meshes/teapot.obj")'),
    ("scene.objects.0.material", {"type": "gltf"},
     "scene.objects[0].material.type: \"gltf\" needs a .glb or .gltf mesh"),
    ("scene.objects.9.mesh", "meshes/duck.glb.obj",
     "scene.objects[9].material.type: \"gltf\" needs a .glb or .gltf mesh"),
    ("scene.objects", [], "scene.objects: must have at least 1 item (got 0)"),
    ("scene.ground.resolution", 2000, "scene.ground.resolution: must be <= 1025 (got 2000)"),
    ("format", "gltf", 'format: must be "envpaint-project"'),
    ("format", ..., "format: must be"),
    ("version", 7, "version 7 is newer than this envpaint supports (1)"),
    ("version", 0, "version: unknown version 0"),
    ("version", "1", "version: must be an integer"),
    ("version", ..., "version: must be an integer (missing)"),
]


@pytest.mark.parametrize(("where", "value", "expected"), BAD, ids=[f"{w}={v!r}" for w, v, _ in BAD])
def test_bad_field_is_named(where: str, value: Any, expected: str) -> None:
    doc = doc_of(full_project())
    set_at(doc, where, value)
    with pytest.raises(ProjectError) as info:
        parse_doc(doc)
    assert str(info.value).startswith("project.json: ")
    assert expected in str(info.value)


def test_message_format_matches_the_documented_example() -> None:
    doc = doc_of(full_project())
    doc["strokes"][2]["radius"] = -1
    with pytest.raises(ProjectError) as info:
        parse_doc(doc)
    assert str(info.value) == "project.json: strokes[2].radius: must be > 0 (got -1)"
    assert info.value.source == "project.json"


def test_newer_version_is_reported_before_unknown_fields() -> None:
    doc = {"format": "envpaint-project", "version": 2, "brand_new": {}}
    with pytest.raises(ProjectError, match=r"version 2 is newer than this envpaint supports \(1\)"):
        parse_doc(doc)


@pytest.mark.parametrize(
    ("literal", "expected"),
    [("NaN", "nan"), ("Infinity", "inf"), ("-Infinity", "-inf"), ("1e400", "inf"),
     ("1" * 400, "inf")],
)
def test_non_finite_numbers_are_refused(literal: str, expected: str) -> None:
    text = dump_project(full_project()).replace('"radius": 0.05', f'"radius": {literal}', 1)
    with pytest.raises(ProjectError) as info:
        parse_project(text)
    assert "strokes[0].radius: must be a finite number" in str(info.value)
    assert expected in str(info.value)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("", "not JSON"),
        ("{", "not JSON"),
        ("hello", "not JSON"),
        ("[1, 2]", "(top level): must be an object"),
        ("null", "(top level): must be an object"),
        ('{"format": "envpaint-project", "format": "x", "version": 1}', 'duplicate key "format"'),
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ('{"format": "envpaint-project", "version": 1, "a": ' + "9" * 5000 + "}",
         "a: must be a finite number"),
        ('{"format": "envpaint-project", "version": 1, "x\\ud800": 1}', "not valid Unicode"),
        ('{"format": "envpaint-project", "version": 1, "scene": {"objects": '
         '[{"name": "\\udc00", "mesh": "a.obj"}]}}', "scene.objects[0].name: not valid Unicode"),
    ],
)
def test_malformed_text(text: str, expected: str) -> None:
    with pytest.raises(ProjectError) as info:
        parse_project(text, "p.json")
    assert expected in str(info.value)


def test_non_utf8_bytes() -> None:
    good = dump_project(Project.default()).encode("utf-8")
    assert parse_project(b"\xef\xbb\xbf" + good) == Project.default()  # a BOM is fine
    with pytest.raises(ProjectError, match="not UTF-8"):
        parse_project(good.replace(b'"bunny"', b'"bun\xffny"', 1))
    with pytest.raises(ProjectError, match="not UTF-8"):
        parse_project(dump_project(Project.default()).encode("utf-16"))


def test_wrong_argument_type() -> None:
    with pytest.raises(ProjectError, match="expected str or bytes"):
        parse_project(123)  # type: ignore[arg-type]
    with pytest.raises(ProjectError, match="expected a Project"):
        dump_project({"scene": {}})  # type: ignore[arg-type]


def test_files_over_64_mib_are_refused(tmp_path: Path) -> None:
    big = tmp_path / "big.json"
    with open(big, "wb") as f:
        f.truncate(64 * 1024 * 1024 + 1)  # sparse: no real disk use
    with pytest.raises(ProjectError, match="larger than 64 MiB"):
        load_project(big)
    with pytest.raises(ProjectError, match="larger than 64 MiB"):
        parse_project(b" " * (64 * 1024 * 1024 + 1))


def test_load_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ProjectError, match="cannot read"):
        load_project(tmp_path / "nope.json")


def test_dump_refuses_an_invalid_project() -> None:
    with pytest.raises(ProjectError, match=r"strokes\[0\].radius: must be > 0"):
        dump_project(dataclasses.replace(Project.default(), strokes=(stroke(radius=-1.0),)))
    with pytest.raises(ProjectError, match=r"strokes\[0\].color\[0\]: must be a finite"):
        dump_project(dataclasses.replace(Project.default(),
                                         strokes=(stroke(color=(float("nan"), 0.0, 0.0)),)))


# ----------------------------------------------------------------------------- fuzz

json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4)
    | st.dictionaries(st.text(max_size=8), children, max_size=4),
    max_leaves=20,
)


def parse_or_project_error(text: str | bytes) -> None:
    """Parsing either succeeds with a project that survives a round trip, or raises ProjectError."""
    try:
        project = parse_project(text)
    except ProjectError:
        return
    assert parse_project(dump_project(project)) == project


@given(json_values)
def test_fuzz_random_json(value: Any) -> None:
    parse_or_project_error(json.dumps(value))
    parse_or_project_error(json.dumps({"format": "envpaint-project", "version": 1, "scene": value}))


def json_paths(node: Any, where: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [where]
    if isinstance(node, dict):
        for k, v in node.items():
            out += json_paths(v, (*where, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += json_paths(v, (*where, i))
    return out


FULL_DOC = doc_of(full_project())
FULL_PATHS = json_paths(FULL_DOC)[1:]


@settings(suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.tuples(st.sampled_from(FULL_PATHS), st.sampled_from(["set", "delete", "add"]),
                          json_values), min_size=1, max_size=3))
def test_fuzz_mutated_valid_file(mutations: list[tuple[tuple[Any, ...], str, Any]]) -> None:
    doc = copy.deepcopy(FULL_DOC)
    for where, action, value in mutations:
        node: Any = doc
        try:
            for key in where[:-1]:
                node = node[key]
            if action == "set":
                node[where[-1]] = value
            elif action == "delete":
                del node[where[-1]]
            elif isinstance(node, dict):
                node["new"] = value
            else:
                node.append(value)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed this spot
    parse_or_project_error(json.dumps(doc))


FULL_TEXT = dump_project(full_project()).encode("utf-8")


@given(st.integers(0, len(FULL_TEXT) - 1), st.integers(0, 8), st.binary(max_size=4))
def test_fuzz_byte_edits(start: int, length: int, replacement: bytes) -> None:
    parse_or_project_error(FULL_TEXT[:start] + replacement + FULL_TEXT[start + length:])


@given(st.binary(max_size=64))
def test_fuzz_random_bytes(data: bytes) -> None:
    parse_or_project_error(data)


# ----------------------------------------------------------------------------- files


def test_save_and_load(tmp_path: Path) -> None:
    path = tmp_path / "design.json"
    save_project(path, full_project())
    loaded = load_project(path)
    assert loaded == full_project()
    assert loaded.path == path
    assert os.listdir(tmp_path) == ["design.json"]


@pytest.mark.parametrize("failing", ["replace", "fsync"])
def test_failed_save_leaves_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                         failing: str) -> None:
    path = tmp_path / "design.json"
    save_project(path, Project.default())
    before = path.read_bytes()

    def boom(*args: Any) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, failing, boom)
    with pytest.raises(ProjectError, match="cannot save: No space left on device"):
        save_project(path, full_project())
    monkeypatch.undo()
    assert path.read_bytes() == before
    assert os.listdir(tmp_path) == ["design.json"]  # no temporary file left behind


def test_invalid_project_is_never_written(tmp_path: Path) -> None:
    path = tmp_path / "design.json"
    with pytest.raises(ProjectError):
        save_project(path, dataclasses.replace(Project.default(), strokes=(stroke(radius=0.0),)))
    assert not path.exists()


@pytest.mark.skipif(os.name != "posix", reason="POSIX permission bits")
def test_save_keeps_the_file_mode(tmp_path: Path) -> None:
    path = tmp_path / "design.json"
    save_project(path, Project.default())
    path.chmod(0o640)
    save_project(path, full_project())
    assert path.stat().st_mode & 0o777 == 0o640


def test_parse_with_base_dir_sets_path(tmp_path: Path) -> None:
    p = parse_project(dump_project(Project.default()), "scene.json", base_dir=tmp_path)
    assert p.path == tmp_path / "scene.json"
    assert parse_project(dump_project(Project.default())).path is None


# ----------------------------------------------------------------------------- resolve_path


@pytest.fixture
def layout(tmp_path: Path) -> tuple[Project, Path, Path]:
    """A project folder with a mesh, and a shared folder outside it."""
    folder, shared = tmp_path / "proj", tmp_path / "shared"
    (folder / "meshes").mkdir(parents=True)
    shared.mkdir()
    (folder / "meshes" / "a.obj").write_text("")
    (shared / "studio.exr").write_text("")
    project = dataclasses.replace(Project.default(), path=folder / "project.json")
    return project, folder.resolve(), shared.resolve()


def test_resolve_inside_the_folder(layout: tuple[Project, Path, Path]) -> None:
    project, folder, _ = layout
    assert resolve_path(project, "meshes/a.obj") == folder / "meshes" / "a.obj"
    assert resolve_path(project, "meshes/../meshes/a.obj") == folder / "meshes" / "a.obj"
    assert resolve_path(project, "not/yet/there.obj") == folder / "not" / "yet" / "there.obj"


@pytest.mark.parametrize("bad", ["../shared/studio.exr", "meshes/../../x", "..", "C:/x.obj"])
def test_resolve_refuses_escapes(layout: tuple[Project, Path, Path], bad: str) -> None:
    with pytest.raises(ProjectError, match=r"leaves the project folder|absolute"):
        resolve_path(layout[0], bad)


def test_resolve_refuses_absolute(layout: tuple[Project, Path, Path]) -> None:
    project, folder, shared = layout
    with pytest.raises(ProjectError, match="absolute paths are refused"):
        resolve_path(project, str(shared / "studio.exr"))
    with pytest.raises(ProjectError, match="absolute paths are refused"):
        resolve_path(project, str(folder / "meshes" / "a.obj"))  # even inside: not portable


@pytest.mark.skipif(not hasattr(os, "symlink"), reason="needs symlinks")
def test_resolve_refuses_symlinks_that_leave(layout: tuple[Project, Path, Path]) -> None:
    project, folder, shared = layout
    (folder / "out").symlink_to(shared)
    (folder / "inner").symlink_to(folder / "meshes")
    with pytest.raises(ProjectError, match="leaves the project folder"):
        resolve_path(project, "out/studio.exr")
    assert resolve_path(project, "inner/a.obj") == folder / "meshes" / "a.obj"


def test_allowed_roots(layout: tuple[Project, Path, Path]) -> None:
    project, _, shared = layout
    roots, exr = [shared], shared / "studio.exr"
    assert resolve_path(project, str(exr), allowed_roots=roots) == exr
    assert resolve_path(project, "../shared/studio.exr", allowed_roots=roots) == exr
    with pytest.raises(ProjectError):
        resolve_path(project, "../elsewhere/x.exr", allowed_roots=roots)


@pytest.mark.parametrize(
    ("text", "expected"),
    [("builtin:bunny", "builtin mesh"), ("a\\b.obj", "'/'"), ("a\0b", "NUL")],
)
def test_resolve_refuses_odd_text(layout: tuple[Project, Path, Path], text: str,
                                  expected: str) -> None:
    with pytest.raises(ProjectError, match=expected):
        resolve_path(layout[0], text)


def test_resolve_without_a_project_folder() -> None:
    with pytest.raises(ProjectError, match="no folder"):
        resolve_path(Project.default(), "meshes/a.obj")
