"""Compositing: the designed object in a photograph, with its shadow on the ground.

- ``spec``: the project file's ``"composite"`` settings (plate, camera match, shadow catcher);
- ``plate``: loading the background photo, and the eyedropper on it;
- ``shadow``: the ground's transfer with and without the object;
- ``render``: the differential composite (Debevec 1998);
- ``output``: writing the composite and its environment map;
- ``cli``: the ``envpaint composite`` subcommand.

This module imports nothing, so ``envpaint.io.project`` can import ``spec`` without a cycle.
"""
