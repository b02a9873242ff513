"""envpaint: design HDR environment maps by painting the look you want onto a 3D model.

The layers, from the bottom: ``maths`` (SRBF lights, solver, rotation), ``materials``,
``precompute`` (Embree visibility, cache), ``io`` (meshes, images, projects), ``render``,
and on top ``design`` (the Python API) and ``cli``.
"""

__version__ = "0.1.0"
