"""The World that shows envpaint's map: an Environment Texture node (made if missing) feeding
the World's Background, its image reloaded in place whenever the map file changes.

The map is in envpaint's ``blender`` layout, which assumes an Environment Texture with no
Mapping node (docs/conventions.md), so the node's Vector input is left unlinked.
"""

from __future__ import annotations

import os

import bpy

NODE_NAME = "envpaint map"
LINEAR = ("Linear Rec.709", "Linear")  # Blender 4.x's name, then the older one


def _background(tree: bpy.types.NodeTree) -> bpy.types.Node:
    """The Background node feeding the World Output (both made if missing)."""
    output = next((n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputWorld"
                   and n.is_active_output), None) or next(
        (n for n in tree.nodes if n.bl_idname == "ShaderNodeOutputWorld"), None)
    if output is None:
        output = tree.nodes.new("ShaderNodeOutputWorld")
        output.location = (300, 0)
    surface = output.inputs["Surface"]
    if surface.is_linked and surface.links[0].from_node.bl_idname == "ShaderNodeBackground":
        return surface.links[0].from_node
    background = tree.nodes.new("ShaderNodeBackground")
    background.location = (output.location.x - 200, output.location.y)
    tree.links.new(background.outputs["Background"], surface)
    return background


def show_map(scene: bpy.types.Scene, path: str) -> bpy.types.Image:
    """Light ``scene``'s World with the map at ``path``: the same image reloaded in place
    when it is already there."""
    world = scene.world
    if world is None:
        world = scene.world = bpy.data.worlds.new("envpaint")
    world.use_nodes = True
    tree = world.node_tree
    node = tree.nodes.get(NODE_NAME)
    if node is None or node.bl_idname != "ShaderNodeTexEnvironment":
        node = tree.nodes.new("ShaderNodeTexEnvironment")
        node.name, node.label = NODE_NAME, "envpaint"
    background = _background(tree)
    node.location = (background.location.x - 300, background.location.y)
    node.projection, node.interpolation = "EQUIRECTANGULAR", "Linear"
    if not background.inputs["Color"].is_linked or \
            background.inputs["Color"].links[0].from_node != node:
        tree.links.new(node.outputs["Color"], background.inputs["Color"])
    image = node.image
    path = os.path.abspath(path)
    if image is not None and os.path.abspath(bpy.path.abspath(image.filepath)) == path:
        image.reload()
    else:
        image = bpy.data.images.load(path, check_existing=True)
        image.reload()  # check_existing may hand back a stale copy of the same file
        node.image = image
    for name in LINEAR:
        try:
            image.colorspace_settings.name = name
            break
        except TypeError:
            continue
    world.update_tag()
    return image
