"""The artist's session, run inside Blender (the bpy module) by test_blender.py:

    python blender_scenario.py ADDON.zip ENVPAINT_EXECUTABLE PROJECT.json OUT_DIR

installs the add-on's zip as an extension (Install from Disk), builds a scene (a Lambert
sphere, a camera with a background photo), connects (the add-on starts envpaint serve on
PROJECT), sends, paints one stroke through the protocol, waits for the World to follow,
renders the World-lit scene with Cycles (direct light only), moves the sphere and sends
again, stops the server under the add-on's feet, reconnects, disconnects, and imports the
project's map. Everything it sees goes to OUT_DIR/report.json; the test judges it.
Blender's timers do not run in the bpy module, so the script calls the add-on's timer
function itself, at the timer's own interval.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import time
from pathlib import Path

import bpy
from mathutils import Vector

ZIP, EXECUTABLE, PROJECT, OUT = sys.argv[-4:]
OUT_DIR = Path(OUT)
WIDTH, HEIGHT = 96, 72
SPHERE_AT = Vector((0.3, -0.2, 0.55))  # Blender coordinates (Z up)
RADIUS = 0.5
report: dict = {"steps": []}


def step(name: str, **data) -> None:
    report["steps"].append({"step": name, "t": time.perf_counter(), **data})
    print(f"scenario: {name} {json.dumps(data)[:300]}", flush=True)


def save() -> None:
    (OUT_DIR / "report.json").write_text(json.dumps(report, indent=1))


def pump(until, timeout: float = 120.0, what: str = "") -> None:
    """Call the add-on's timer at its interval until ``until()`` holds."""
    deadline = time.monotonic() + timeout
    while not until():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out waiting for {what}; status: {ctl.STATE.status}")
        interval = ctl.tick()
        time.sleep(interval if interval is not None else 0.05)


def envpaint_point(v: Vector) -> list[float]:
    return [v.x, v.z, -v.y]


def world_image_path() -> str:
    node = bpy.context.scene.world.node_tree.nodes["envpaint map"]
    return bpy.path.abspath(node.image.filepath)


def make_scene() -> tuple[bpy.types.Object, bpy.types.Object]:
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    bpy.ops.mesh.primitive_ico_sphere_add(subdivisions=5, radius=RADIUS, location=SPHERE_AT)
    sphere = bpy.context.active_object
    sphere.name = "Sphere"
    bpy.ops.object.shade_smooth()
    material = bpy.data.materials.new("Clay")
    material.use_nodes = True
    tree = material.node_tree
    tree.nodes.remove(tree.nodes["Principled BSDF"])
    diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
    diffuse.inputs["Color"].default_value = (0.7, 0.5, 0.3, 1.0)
    tree.links.new(diffuse.outputs["BSDF"], tree.nodes["Material Output"].inputs["Surface"])
    sphere.data.materials.append(material)

    camera_data = bpy.data.cameras.new("Camera")
    camera_data.lens, camera_data.sensor_width = 50.0, 36.0
    camera = bpy.data.objects.new("Camera", camera_data)
    scene.collection.objects.link(camera)
    camera.location = SPHERE_AT + Vector((0.6, -3.0, 0.9))
    camera.rotation_euler = (SPHERE_AT - camera.location).to_track_quat("-Z", "Y").to_euler()
    scene.camera = camera
    scene.render.resolution_x, scene.render.resolution_y = WIDTH, HEIGHT
    scene.render.resolution_percentage = 100

    plate = bpy.data.images.new("plate", 64, 48)
    plate.pixels = [0.4, 0.5, 0.6, 1.0] * (64 * 48)
    plate.filepath_raw = str(OUT_DIR / "plate.png")
    plate.file_format = "PNG"
    plate.save()
    background = camera_data.background_images.new()
    background.image = bpy.data.images.load(str(OUT_DIR / "plate.png"))
    camera_data.show_background_images = True

    for o in scene.objects:
        o.select_set(o is sphere)
    bpy.context.view_layer.objects.active = sphere
    return sphere, camera


def material_mapping() -> dict:
    """What the add-on makes of a Principled BSDF and of an Emission shader."""
    bpy.ops.mesh.primitive_cube_add(size=0.2, location=(5, 5, 5))
    cube = bpy.context.active_object
    principled = bpy.data.materials.new("Gold")
    principled.use_nodes = True
    node = principled.node_tree.nodes["Principled BSDF"]
    node.inputs["Base Color"].default_value = (0.9, 0.6, 0.2, 1.0)
    node.inputs["Metallic"].default_value = 1.0
    node.inputs["Roughness"].default_value = 0.3
    cube.data.materials.append(principled)
    as_principled = scene_data.material_spec(cube)
    emission = bpy.data.materials.new("Glow")
    emission.use_nodes = True
    tree = emission.node_tree
    glow = tree.nodes.new("ShaderNodeEmission")
    glow.inputs["Color"].default_value = (0.2, 0.4, 0.8, 1.0)
    tree.links.new(glow.outputs["Emission"], tree.nodes["Material Output"].inputs["Surface"])
    cube.data.materials[0] = emission
    as_emission = scene_data.material_spec(cube)
    bpy.data.objects.remove(cube)
    return {"principled": as_principled, "emission": as_emission}


def render(path: Path) -> None:
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 512
    scene.cycles.use_adaptive_sampling = False
    scene.cycles.use_denoising = False
    # envpaint's interreflected bounces (0: direct light only), as the test read them
    bounces = int(os.environ.get("ENVPAINT_TEST_BOUNCES", "0"))
    scene.cycles.max_bounces = scene.cycles.diffuse_bounces = bounces
    scene.cycles.glossy_bounces = scene.cycles.transmission_bounces = 0
    scene.cycles.filter_width = 0.01  # a ray through each pixel's centre, as envpaint's view
    scene.cycles.seed = 1
    scene.render.film_transparent = True  # alpha: which pixels the object covers
    scene.render.threads_mode, scene.render.threads = "FIXED", 2
    scene.view_settings.view_transform = "Standard"
    scene.render.image_settings.file_format = "OPEN_EXR"
    scene.render.image_settings.color_mode = "RGBA"
    scene.render.image_settings.color_depth = "32"
    scene.render.filepath = str(path)
    bpy.ops.render.render(write_still=True)


OUT_DIR.mkdir(parents=True, exist_ok=True)
sphere, camera = make_scene()
bpy.ops.extensions.package_install_files(filepath=ZIP, repo="user_default",
                                         enable_on_install=True)
ADDON = "bl_ext.user_default.envpaint_link"
assert ADDON in bpy.context.preferences.addons, list(bpy.context.preferences.addons.keys())
ctl = sys.modules[f"{ADDON}.controller"]
scene_data = sys.modules[f"{ADDON}.scene_data"]
prefs = bpy.context.preferences.addons[ADDON].preferences
prefs.executable, prefs.project_file, prefs.open_browser = EXECUTABLE, PROJECT, False
prefs.map_width = prefs.import_width = 256
report["materials"] = material_mapping()
for o in bpy.context.scene.objects:
    o.select_set(o is sphere)
step("scene built", fov_y=scene_data.fov_y(camera, bpy.context.scene))

assert bpy.ops.envpaint.connect() == {"FINISHED"}
step("connected", url_port=ctl.STATE.link.base)
pump(lambda: ctl.STATE.timings, what="the first map")
step("first map", path=world_image_path())

maps_before = len(ctl.STATE.timings)
assert bpy.ops.envpaint.send() == {"FINISHED"}
link = ctl.STATE.link


def scene_names() -> list[str]:
    return [o["name"] for o in (link.state or {}).get("scene", {}).get("objects", [])]


pump(lambda: scene_names() == ["Sphere"] and (link.state or {}).get("composite") is not None
     and len(ctl.STATE.timings) > maps_before, what="the sent scene")
sent_state = link.state
step("sent", state=sent_state)

eye = Vector(envpaint_point(camera.location))
centre = Vector(envpaint_point(SPHERE_AT))
normal = ((eye - centre).normalized() + Vector((0.35, 0.5, 0.0))).normalized()
point = centre + normal * RADIUS * 0.995
maps_before = len(ctl.STATE.timings)
stroke = {"brush": "diffuse", "color": [1.4, 0.45, 0.12], "points": [list(point)],
          "radius": 0.2, "eye": list(eye)}
# the main thread keeps ticking meanwhile, as Blender's would: the ack is read afterwards
seq = link.send({"type": "stroke.add", "stroke": stroke})
pump(lambda: len(ctl.STATE.timings) > maps_before and len(link.state["strokes"]) == 1,
     what="the stroke's map")
answer = link.wait(seq)
assert answer["type"] == "ack", answer
painted = ctl.STATE.timings[-1]
step("painted", timing=painted, revision=link.state["revision"], state=link.state)
(OUT_DIR / "painted-map.exr").write_bytes(Path(world_image_path()).read_bytes())
shutil.copy(PROJECT, Path(PROJECT).with_name("painted-snapshot.json"))  # saved before the ack

render(OUT_DIR / "cycles.exr")
step("rendered")

# two more solved changes (the stroke's colour), for more than one solve -> World figure
stroke_id = answer["id"]
for colour in ([1.2, 0.5, 0.2], [1.4, 0.45, 0.12]):
    maps_before = len(ctl.STATE.timings)
    seq = link.send({"type": "stroke.update", "id": stroke_id, "changes": {"color": colour}})
    pump(lambda before=maps_before: len(ctl.STATE.timings) > before,
         what="the changed stroke's map")
    assert link.wait(seq)["type"] == "ack"
    step("recoloured", timing=ctl.STATE.timings[-1])

sphere.location = SPHERE_AT + Vector((0.25, 0.0, 0.0))
bpy.context.view_layer.update()
maps_before = len(ctl.STATE.timings)
uploads_before = dict(ctl.STATE.uploads)
assert bpy.ops.envpaint.send() == {"FINISHED"}
pump(lambda: link.state["scene"]["objects"][0]["transform"] !=
     sent_state["scene"]["objects"][0]["transform"] and len(ctl.STATE.timings) > maps_before,
     what="the moved scene")
step("moved", state=link.state, same_mesh=uploads_before == ctl.STATE.uploads)
(OUT_DIR / "moved-map.exr").write_bytes(Path(world_image_path()).read_bytes())

server = ctl.STATE.server
server.process.kill()  # the server goes away under the add-on
pump(lambda: ctl.STATE.link is None, timeout=60, what="the lost link")
step("server gone", status=ctl.STATE.status, world=world_image_path())
ctl.STATE.server = None
resent = bpy.ops.envpaint.send()  # starts a new server on the same project, sends again
step("sent to a new server", result=list(resent), status=ctl.STATE.status)
pump(lambda: ctl.STATE.link is not None and ctl.STATE.link.state is not None
     and len(ctl.STATE.link.state["strokes"]) == 1, what="the new server's state")
process = ctl.STATE.server.process
assert bpy.ops.envpaint.disconnect() == {"FINISHED"}
step("disconnected", exit_code=process.returncode, status=ctl.STATE.status,
     world=world_image_path())

assert bpy.ops.envpaint.import_map(filepath=PROJECT) == {"FINISHED"}
stem = Path(PROJECT).stem
pump(lambda: os.path.basename(world_image_path()) == f"envpaint-{stem}-solved.exr", timeout=300,
     what="the imported map")
step("imported", world=world_image_path(), status=ctl.STATE.status)
report["ok"] = True
save()
print(f"scenario: done ({len(ctl.STATE.timings)} maps)")
