"""Compositing: the designed object in a photograph, with its shadow on the ground.

- ``spec``: reading a project with its ``"composite"`` settings (envpaint.project.CompositeSpec);
- ``plate``: loading the background photo, and the eyedropper on it;
- ``shadow``: the ground's transfer with and without the object;
- ``render``: the differential composite (Debevec 1998);
- ``output``: writing the composite and its environment map;
- ``cli``: the ``envpaint composite`` subcommand.
"""
