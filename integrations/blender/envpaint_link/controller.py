"""The add-on's one live link, driven from Blender's main thread.

``tick()`` is the timer: it applies what the link's threads received (a new map into the
World, a message, a lost server) and returns the next interval, or None once there is
nothing left to watch. Operators (ui.py) call the other functions.
"""

from __future__ import annotations

import atexit
import os
import queue
import subprocess
import tempfile
import threading
import time
import webbrowser
from dataclasses import dataclass, field

import bpy

from . import scene_data, world
from .link import Event, Link, LinkError, Server

TICK_S = 0.1
MOVABLE_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT"}


@dataclass
class _Controller:
    link: Link | None = None
    server: Server | None = None  # the envpaint serve this add-on started
    status: str = "Not connected"
    uploads: dict[str, tuple[str, str]] = field(default_factory=dict)  # name -> digest, path
    confirm_next: bool = False
    #: one entry per map shown: revision, solved_at, fetched_at, world_at (perf_counter s)
    timings: list[dict] = field(default_factory=list)
    imports: queue.Queue[Event] = field(default_factory=queue.Queue)
    imports_running: int = 0


STATE = _Controller()


@atexit.register
def _stop_started_server() -> None:
    """Blender quits without unregistering add-ons: the server started here stops too."""
    if STATE.server is not None:
        STATE.server.stop()


def preferences(context: bpy.types.Context) -> bpy.types.AddonPreferences:
    return context.preferences.addons[__package__].preferences


def map_folder() -> str:
    """Beside the .blend (envpaint/), or a temporary folder for an unsaved file."""
    if bpy.data.filepath:
        return bpy.path.abspath("//envpaint")
    return os.path.join(tempfile.gettempdir(), "envpaint-blender")


def _say(text: str) -> None:
    STATE.status = text
    print(f"envpaint: {text}")  # noqa: T201 (Blender's console)
    wm = bpy.context.window_manager
    for window in getattr(wm, "windows", []):
        for area in window.screen.areas:
            area.tag_redraw()


def _watch() -> None:
    if not bpy.app.timers.is_registered(tick):
        bpy.app.timers.register(tick, first_interval=TICK_S, persistent=True)


def connected() -> bool:
    return STATE.link is not None and not STATE.link.closed


def connect(context: bpy.types.Context) -> str:
    """Link to the server named in the preferences, or to one started here."""
    if connected():
        return f"Connected to {STATE.link.base}"
    prefs = preferences(context)
    url = prefs.server_url.strip()
    if not url:
        if STATE.server is None or not STATE.server.running():
            folder = bpy.path.abspath(prefs.project_folder) if prefs.project_folder else None
            project = bpy.path.abspath(prefs.project_file) if prefs.project_file else None
            _say("starting envpaint serve ...")
            STATE.server = Server.start(prefs.executable, folder=folder, project=project)
        url = STATE.server.url
    link = Link(url, map_folder(), prefs.map_width)
    link.connect()
    STATE.link, STATE.uploads, STATE.confirm_next = link, {}, False
    _watch()
    if prefs.open_browser:
        webbrowser.open(link.url)
    _say(f"connected to {link.base}")
    return STATE.status


def open_designer() -> None:
    if STATE.link is not None:
        webbrowser.open(STATE.link.url)


def disconnect() -> str:
    """Close the link, and stop the server if this add-on started it."""
    if STATE.link is not None:
        STATE.link.close()
        STATE.link = None
    if STATE.server is not None:
        STATE.server.stop()
        STATE.server = None
    _say("disconnected; the World keeps the last map")
    return STATE.status


def send(context: bpy.types.Context) -> list[str]:
    """The selected objects, the active camera and its background plate, to envpaint.
    Returns notes on what was approximated."""
    if not connected():
        connect(context)
    link = STATE.link
    assert link is not None
    objects = [o for o in context.selected_objects if o.type in MOVABLE_TYPES]
    if not objects:
        raise LinkError("select the objects to send to envpaint")
    if len(objects) > 64:
        raise LinkError(f"{len(objects)} objects selected; envpaint takes at most 64")
    depsgraph = context.evaluated_depsgraph_get()
    notes, entries = [], []
    for obj in objects:
        data = scene_data.object_data(obj, depsgraph)
        known = STATE.uploads.get(data.name)
        if known is None or known[0] != data.digest:  # moved objects keep their mesh file
            path = link.upload("mesh", f"{data.name}.glb", data.glb)["path"]
            STATE.uploads[data.name] = (data.digest, path)
        entries.append({"name": data.name, "mesh": STATE.uploads[data.name][1],
                        "material": data.material, "transform": data.transform})
        if data.note:
            notes.append(data.note)
    scene = context.scene
    basis = (link.state or {}).get("scene", {}).get("basis", 162)
    message = {"type": "scene.set", "scene": {"objects": entries,
                                              "ground": bool(scene.envpaint_ground),
                                              "basis": basis}}
    if STATE.confirm_next:
        message["confirm"], STATE.confirm_next = True, False
    link.send(message)
    camera = scene.camera
    if camera is not None and camera.type == "CAMERA":
        try:
            look_at = scene_data.selection_centre(objects)
            link.send(scene_data.camera_message(camera, scene, look_at))
            plate = scene_data.plate_file(camera)
        except (ValueError, OSError) as exc:
            notes.append(str(exc))
            plate = None
        if plate is not None:
            stored = link.upload("plate", *plate)["path"]
            # envpaint's shadow catcher is its ground: without one, the photo is left as is
            link.send({"type": "composite.set", "composite": {
                "plate": stored, "shadow_catcher": bool(scene.envpaint_ground)}})
    _say(f"sent {len(objects)} object{'s' * (len(objects) != 1)}")
    return notes


def import_map(context: bpy.types.Context, project: str) -> str:
    """Solve an envpaint project with the envpaint executable and light the World with it
    (in the background; the World changes when it is done)."""
    prefs = preferences(context)
    stem = os.path.splitext(os.path.basename(project))[0]
    out = os.path.join(map_folder(), f"envpaint-{stem}-solved.exr")
    args = [prefs.executable, "--quiet", "solve", project, "-o", out, "--preset", "blender",
            "--width", str(prefs.import_width)]

    def run() -> None:
        try:
            done = subprocess.run(args, capture_output=True, text=True, stdin=subprocess.DEVNULL)
        except OSError as exc:
            STATE.imports.put(Event("error", {"message": f"cannot run {args[0]}: {exc}"}))
            return
        if done.returncode != 0:
            said = (done.stderr.strip().splitlines() or [f"exit {done.returncode}"])[-1]
            STATE.imports.put(Event("error", {"message": said}))
        else:
            STATE.imports.put(Event("map", {"path": out, "revision": None}))

    os.makedirs(os.path.dirname(out), exist_ok=True)
    STATE.imports_running += 1
    threading.Thread(target=run, daemon=True, name="envpaint import").start()
    _watch()
    _say(f"solving {os.path.basename(project)} ...")
    return STATE.status


def _apply(event: Event) -> None:
    kind, data = event.kind, event.data
    if kind == "map":
        world.show_map(bpy.context.scene, data["path"])
        if data.get("revision") is not None:
            STATE.timings.append({**data, "world_at": time.perf_counter()})
            _say(f"World updated (revision {data['revision']})")
        else:
            _say(f"World lit by {os.path.basename(data['path'])}")
    elif kind == "error":
        _say(f"error: {data.get('message', data)}")
    elif kind == "confirm":
        STATE.confirm_next = True
        _say("envpaint asks to confirm a long precompute: press Send again to go ahead")
    elif kind == "progress":
        _say(f"precomputing: {data.get('stage', '')} {100 * float(data.get('fraction', 0)):.0f} %")
    elif kind == "lost":
        STATE.link = None
        if STATE.server is not None and not STATE.server.running():
            STATE.server = None
        _say(f"the envpaint server went away ({data['reason']}); the World keeps the last map")


def tick() -> float | None:
    """The timer: apply what arrived; None (stop) when nothing is left to watch."""
    link = STATE.link
    events = link.events() if link is not None else []
    while True:
        try:
            events.append(STATE.imports.get_nowait())
            STATE.imports_running -= 1
        except queue.Empty:
            break
    for event in events:
        try:
            _apply(event)
        except (RuntimeError, OSError, ReferenceError) as exc:  # a World or image gone bad
            _say(f"error: {exc}")
    return TICK_S if STATE.link is not None or STATE.imports_running > 0 else None
