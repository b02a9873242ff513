"""envpaint link: paint the lighting in envpaint, and Blender's World follows.

A thin client of an envpaint server over its documented HTTP/WebSocket protocol
(docs/protocol.md in the envpaint repository); it does not import envpaint.
"""

from . import ui


def register() -> None:
    ui.register()


def unregister() -> None:
    ui.unregister()
