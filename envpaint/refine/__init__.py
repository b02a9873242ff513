"""Local refinement of the light basis for specular strokes on sharp materials (issue 14).

A specular stroke on a material narrower than the basis's lobes asks for fine lobes (a finer
icosahedral level) near its vertices' mirror directions (lobes.py); every stroke gets rows
for them (rows.py), and the coarse and fine lights are solved together (solve.py).

    refinement = Refinement(scene, caster, basis.sharpness, cache=cache)
    refinement.add(stroke.id, ids=ids, falloff=falloff, eye=stroke.eye, brush=stroke.brush,
                   coarse_rows=rows, targets=targets, strength=..., locked=..., rotation=R)
    solution = refinement.solve(solver)   # solution.coarse (n, 3), solution.fine (e, 3)
"""

from envpaint.refine.lobes import FineLevel, fine_level, fine_radiance, refinable
from envpaint.refine.rows import FineTransfer
from envpaint.refine.solve import RefinedSolution, Refinement

__all__ = ["FineLevel", "FineTransfer", "RefinedSolution", "Refinement", "fine_level",
           "fine_radiance", "refinable"]
