"""Preferences, operators and the sidebar panel (3D View > Sidebar > envpaint)."""

from __future__ import annotations

import bpy
from bpy.props import BoolProperty, IntProperty, StringProperty

from . import controller
from .link import LinkError


class EnvpaintPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__

    executable: StringProperty(  # type: ignore[valid-type]
        name="envpaint executable", subtype="FILE_PATH", default="envpaint",
        description="The envpaint command (pip install envpaint), started when no server runs")
    server_url: StringProperty(  # type: ignore[valid-type]
        name="Server URL", default="",
        description="Link to a running envpaint serve instead: the URL it printed, with "
        "its token. Empty: start one")
    project_folder: StringProperty(  # type: ignore[valid-type]
        name="Project folder", subtype="DIR_PATH", default="",
        description="Folder of the design a started server opens (empty: envpaint's own)")
    project_file: StringProperty(  # type: ignore[valid-type]
        name="Project file", subtype="FILE_PATH", default="",
        description="An envpaint project (.json) for a started server to open instead")
    map_width: IntProperty(  # type: ignore[valid-type]
        name="Live map width", default=256, min=64, max=1024, step=2,
        description="Width of the map the live link loads into the World after each solve")
    import_width: IntProperty(  # type: ignore[valid-type]
        name="Imported map width", default=2048, min=64, max=8192, step=2)
    open_browser: BoolProperty(  # type: ignore[valid-type]
        name="Open the designer in the browser", default=True)

    def draw(self, context: bpy.types.Context) -> None:
        for name in ("executable", "server_url", "project_folder", "project_file",
                     "map_width", "import_width", "open_browser"):
            self.layout.prop(self, name)


class ENVPAINT_OT_connect(bpy.types.Operator):
    """Link to envpaint (starting a local server if none is set) and open the designer"""

    bl_idname = "envpaint.connect"
    bl_label = "Connect to envpaint"

    def execute(self, context: bpy.types.Context) -> set[str]:
        try:
            if controller.connected():
                controller.open_designer()
            self.report({"INFO"}, controller.connect(context))
        except LinkError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return {"FINISHED"}


class ENVPAINT_OT_send(bpy.types.Operator):
    """Send the selected objects, the active camera and its background image to envpaint"""

    bl_idname = "envpaint.send"
    bl_label = "Send to envpaint"

    def execute(self, context: bpy.types.Context) -> set[str]:
        try:
            notes = controller.send(context)
        except (LinkError, ValueError) as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        for note in notes:
            self.report({"WARNING"}, note)
        self.report({"INFO"}, controller.STATE.status)
        return {"FINISHED"}


class ENVPAINT_OT_disconnect(bpy.types.Operator):
    """Close the live link (and stop the server this add-on started); the World stays"""

    bl_idname = "envpaint.disconnect"
    bl_label = "Disconnect"

    def execute(self, context: bpy.types.Context) -> set[str]:
        self.report({"INFO"}, controller.disconnect())
        return {"FINISHED"}


class ENVPAINT_OT_import_map(bpy.types.Operator):
    """Light the World with an envpaint project's map (solved by the envpaint executable)"""

    bl_idname = "envpaint.import_map"
    bl_label = "Import envpaint Map"

    filepath: StringProperty(subtype="FILE_PATH")  # type: ignore[valid-type]
    filter_glob: StringProperty(default="*.json", options={"HIDDEN"})  # type: ignore[valid-type]

    def invoke(self, context: bpy.types.Context, event: bpy.types.Event) -> set[str]:
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context: bpy.types.Context) -> set[str]:
        if not self.filepath.lower().endswith(".json"):
            self.report({"ERROR"}, f"{self.filepath}: choose an envpaint project (.json)")
            return {"CANCELLED"}
        self.report({"INFO"}, controller.import_map(context, bpy.path.abspath(self.filepath)))
        return {"FINISHED"}


class ENVPAINT_PT_link(bpy.types.Panel):
    bl_label = "envpaint"
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "envpaint"

    def draw(self, context: bpy.types.Context) -> None:
        layout = self.layout
        layout.label(text=controller.STATE.status)
        if controller.connected():
            layout.operator("envpaint.connect", text="Open designer")
            layout.operator("envpaint.send")
            layout.prop(context.scene, "envpaint_ground")
            layout.operator("envpaint.disconnect")
        else:
            layout.operator("envpaint.connect")
        layout.operator("envpaint.import_map")


CLASSES = (EnvpaintPreferences, ENVPAINT_OT_connect, ENVPAINT_OT_send,
           ENVPAINT_OT_disconnect, ENVPAINT_OT_import_map, ENVPAINT_PT_link)


def register() -> None:
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.envpaint_ground = BoolProperty(
        name="envpaint ground plane", default=False,
        description="Let envpaint add its own ground plane under the objects sent")


def unregister() -> None:
    if controller.connected() or controller.STATE.server is not None:
        controller.disconnect()
    del bpy.types.Scene.envpaint_ground
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
