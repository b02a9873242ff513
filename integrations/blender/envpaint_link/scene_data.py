"""What the add-on sends: Blender objects, materials, camera and plate in envpaint's terms.

Axes: envpaint is Y-up like glTF; Blender is Z-up. A Blender point (x, y, z) is envpaint's
(x, z, -y), the glTF importer's conversion that envpaint's ``blender`` map preset assumes
(docs/conventions.md). Meshes are sent in object space, converted the same way, and each
object's placement as its own transform, so moving an object changes only the transform.
"""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass

import bpy
import numpy as np
from mathutils import Matrix, Vector

from .glb import encode_glb

#: Blender world -> envpaint world (a rotation: its inverse is its transpose)
TO_ENVPAINT = Matrix(((1, 0, 0, 0), (0, 0, 1, 0), (0, -1, 0, 0), (0, 0, 0, 1)))
PLATE_TYPES = {"png": ".png", "jpeg": ".jpg", "jpg": ".jpg", "open_exr": ".exr", "hdr": ".hdr"}


def to_envpaint(v: Vector) -> list[float]:
    p = TO_ENVPAINT @ Vector((v[0], v[1], v[2], 1.0))
    return [p[0], p[1], p[2]]


@dataclass
class ObjectData:
    name: str
    glb: bytes
    material: dict
    transform: list[float]
    note: str | None = None

    @property
    def digest(self) -> str:
        return hashlib.sha1(self.glb).hexdigest()


def object_data(obj: bpy.types.Object, depsgraph: bpy.types.Depsgraph) -> ObjectData:
    """The evaluated mesh (modifiers applied) in object space, its material and transform."""
    evaluated = obj.evaluated_get(depsgraph)
    mesh = evaluated.to_mesh()
    try:
        mesh.calc_loop_triangles()
        co = np.empty(len(mesh.vertices) * 3, np.float32)
        mesh.vertices.foreach_get("co", co)
        tris = np.empty(len(mesh.loop_triangles) * 3, np.int32)
        mesh.loop_triangles.foreach_get("vertices", tris)
    finally:
        evaluated.to_mesh_clear()
    co = co.reshape(-1, 3)
    yup = np.stack([co[:, 0], co[:, 2], -co[:, 1]], axis=1)
    matrix = TO_ENVPAINT @ obj.matrix_world @ TO_ENVPAINT.transposed()
    material, note = material_spec(obj)
    return ObjectData(obj.name, encode_glb(yup, tris.reshape(-1, 3), obj.name), material,
                      [matrix[i][j] for i in range(4) for j in range(4)], note)


def _colour(socket: bpy.types.NodeSocket) -> list[float]:
    return [min(1.0, max(0.0, float(c))) for c in socket.default_value[:3]]


def _number(socket: bpy.types.NodeSocket) -> float:
    return min(1.0, max(0.0, float(socket.default_value)))


def surface_node(material: bpy.types.Material) -> bpy.types.ShaderNode | None:
    """The shader node feeding the material output's Surface (Cycles' output first)."""
    if not material.use_nodes or material.node_tree is None:
        return None
    tree = material.node_tree
    output = tree.get_output_node("CYCLES") or tree.get_output_node("ALL")
    if output is None or not output.inputs["Surface"].is_linked:
        return None
    return output.inputs["Surface"].links[0].from_node


def material_spec(obj: bpy.types.Object) -> tuple[dict, str | None]:
    """envpaint's material for the object's active material, and a note when it was
    approximated: Principled BSDF -> principled (base colour, metallic, roughness, and the
    IOR as Mitsuba's specular); any other shader -> lambert with its base colour."""
    material = obj.active_material
    if material is None:
        return {"type": "lambert", "albedo": [0.8, 0.8, 0.8]}, None
    node = surface_node(material)
    if node is None:
        return ({"type": "lambert", "albedo": [min(1.0, max(0.0, c)) for c in
                                               material.diffuse_color[:3]]},
                f"{obj.name}: {material.name} has no shader nodes; sent as Lambert with its "
                "viewport colour")
    linked = [s.name for s in node.inputs if s.is_linked and s.name in
              ("Base Color", "Color", "Metallic", "Roughness")]
    textured = (f"; {', '.join(linked)} from a texture: its value in the node is used"
                if linked else "")
    if node.bl_idname == "ShaderNodeBsdfPrincipled":
        ior = max(1.0, float(node.inputs["IOR"].default_value))
        specular = min(1.0, ((ior - 1) / (ior + 1)) ** 2 / 0.08)  # docs/project-format.md
        spec = {"type": "principled", "albedo": _colour(node.inputs["Base Color"]),
                "metallic": _number(node.inputs["Metallic"]),
                "roughness": _number(node.inputs["Roughness"]), "specular": specular}
        return spec, (f"{obj.name}: {material.name}{textured}" if textured else None)
    colour = node.inputs.get("Base Color") or node.inputs.get("Color")
    albedo = _colour(colour) if colour is not None and colour.type == "RGBA" else [0.8] * 3
    exact = node.bl_idname == "ShaderNodeBsdfDiffuse" and \
        float(node.inputs["Roughness"].default_value) == 0.0
    note = None if exact and not textured else (
        f"{obj.name}: {material.name}'s {node.name} sent as Lambert with its colour{textured}")
    return {"type": "lambert", "albedo": albedo}, note


def fov_y(camera: bpy.types.Object, scene: bpy.types.Scene) -> float:
    """The camera's vertical field of view in degrees at the scene's render aspect."""
    data = camera.data
    if data.type != "PERSP":
        raise ValueError(f"{camera.name}: only perspective cameras can be sent (this one is "
                         f"{data.type.lower()})")
    r = scene.render
    width, height = r.resolution_x * r.pixel_aspect_x, r.resolution_y * r.pixel_aspect_y
    fit = data.sensor_fit
    if fit == "AUTO":
        fit = "HORIZONTAL" if width >= height else "VERTICAL"
        half = data.sensor_width / 2 * (height / width if fit == "HORIZONTAL" else 1.0)
    elif fit == "HORIZONTAL":
        half = data.sensor_width / 2 * height / width
    else:
        half = data.sensor_height / 2
    return math.degrees(2 * math.atan(half / data.lens))


def camera_message(camera: bpy.types.Object, scene: bpy.types.Scene,
                   look_at: Vector | None) -> dict:
    """camera.set: eye, a target along the view axis (at the distance of ``look_at``),
    fov_y. The camera's roll is not sent: envpaint's camera keeps +Y up."""
    world = camera.matrix_world
    eye = world.translation
    forward = -(world.to_3x3() @ Vector((0, 0, 1))).normalized()
    distance = (look_at - eye).dot(forward) if look_at is not None else 0.0
    target = eye + forward * (distance if distance > 1e-3 else 1.0)
    return {"type": "camera.set", "eye": to_envpaint(eye), "target": to_envpaint(target),
            "fov_y": fov_y(camera, scene)}


def plate_file(camera: bpy.types.Object) -> tuple[str, bytes] | None:
    """(file name, bytes) of the camera's first background image, if it has one."""
    for background in camera.data.background_images:
        image = background.image
        if background.source != "IMAGE" or image is None:
            continue
        ending = PLATE_TYPES.get(image.file_format.lower())
        name = bpy.path.basename(image.filepath) or image.name
        stem = os.path.splitext(name)[0] or "plate"
        if image.packed_file is not None:
            data = bytes(image.packed_file.data)
        else:
            path = bpy.path.abspath(image.filepath, library=image.library)
            with open(path, "rb") as fh:
                data = fh.read()
            ending = ending or os.path.splitext(path)[1].lower()
        if ending not in PLATE_TYPES.values():
            raise ValueError(f"{camera.name}'s background image {name}: envpaint takes PNG, "
                             "JPEG, EXR or HDR plates")
        return stem + ending, data
    return None


def selection_centre(objects: list[bpy.types.Object]) -> Vector | None:
    corners = [o.matrix_world @ Vector(c) for o in objects for c in o.bound_box]
    if not corners:
        return None
    return sum(corners, Vector((0, 0, 0))) / len(corners)
