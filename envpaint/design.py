"""A lighting design: a scene, its transfer, the strokes, the rotation and the solved lights.

This is the Python API behind the CLI and the server:

    design = Design(default_scene())
    design.add_stroke(Stroke("s1", "diffuse", color, points, radius, eye))
    image = design.environment(2048)          # (1024, 2048, 3) lat-long, linear RGB

``coefficients`` are the solved lights on the fixed centres, before rotation; ``lighting``
is what is shown and exported: P(R(J)) coefficients (maths/rotation.py).
"""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Callable
from functools import cached_property
from typing import Any

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from envpaint.base.image import BaseMap
from envpaint.base.layer import FixedLayer, base_projection, projection_under
from envpaint.base.shading import FixedShading
from envpaint.errors import StrokeError
from envpaint.lights import matching
from envpaint.lights.field import radiance as light_radiance
from envpaint.lights.placed import PlacedLight, rotated
from envpaint.lights.placement import place
from envpaint.lights.shapes import Light
from envpaint.maths.blas import single_threaded
from envpaint.maths.qp import solve_nonnegative
from envpaint.maths.rotation import DragSolver, euler_derivatives, euler_matrix
from envpaint.maths.solver import Contribution, LightingSolver, SolverSettings, brush_weights
from envpaint.maths.srbf import SRBFBasis, lobe_integral, product_integral_slope
from envpaint.precompute.bounce import bounce_matrix
from envpaint.precompute.cache import ArrayCache
from envpaint.precompute.pipeline import DEFAULT_BOUNCES, Progress, precompute
from envpaint.precompute.raycast import RayCaster
from envpaint.refine import RefinedSolution, Refinement, fine_radiance
from envpaint.refine.lobes import scene_level
from envpaint.scene import Scene
from envpaint.strokes import Stroke, coverage
from envpaint.transfer import SceneTransfer

F64 = NDArray[np.float64]
#: width of the map placed lights are drawn into for shading when there is no base
LIGHTS_WIDTH = 2048


class Design:
    def __init__(
        self,
        scene: Scene,
        *,
        basis_size: int = 162,
        samples: int = 256,
        solver: SolverSettings | None = None,
        prior: F64 | None = None,
        cache: ArrayCache | None = None,
        progress: Progress | None = None,
        threads: int | None = None,
        transfer: SceneTransfer | None = None,
        bounces: int = DEFAULT_BOUNCES,
        refine: bool = False,
    ) -> None:
        self.scene = scene
        self.basis = transfer.basis if transfer else SRBFBasis.icosahedral(basis_size)
        self.samples, self.bounces = samples, bounces  # bounces: interreflection (0: direct)
        self.transfer = transfer or precompute(scene, self.basis, samples=samples, cache=cache,
                                               progress=progress, threads=threads,
                                               bounces=bounces)
        self.solver = LightingSolver(self.basis.size, solver)
        self.strokes: dict[str, Stroke] = {}
        self.rotation = np.zeros(3)
        self._rotation_operator: tuple[tuple[float, ...], F64] = ((), np.eye(self.basis.size))
        self.base: BaseMap | None = None  # a full-resolution HDRI under the lights
        self.lights: dict[str, PlacedLight] = {}  # placed lights, fixed in the solve
        self.matched: tuple[str, ...] = ()  # ... but these, whose radiance it solves for
        self._projections = matching.Projections(self.basis)
        self._fixed: dict[tuple[Any, ...], FixedShading] = {}
        self._fixed_lock = threading.Lock()
        # refined lights: fine lobes near specular strokes on sharp materials (envpaint/refine)
        self.fine: RefinedSolution | None = None
        self.refinement = refinement_for(self, cache) if refine else None
        #: False (the designer): a solve while a fine table is being built shows the coarse
        #: lights alone (``refinement_due`` once it is built), instead of waiting for it
        self.wait_for_tables = True
        self.set_prior(constant_prior(self.basis, (0.5, 0.5, 0.5)) if prior is None else prior)

    # -- lights -----------------------------------------------------------------------
    def set_prior(self, coeffs: F64) -> None:
        """The starting environment (n, 3), e.g. ``constant_prior`` or ``project_samples``;
        lobes only, so a base (``set_base``) is dropped."""
        if self.base is not None:
            self.base = None
            with self._fixed_lock:
                self._fixed.clear()
        self.solver.prior = np.array(coeffs, dtype=np.float64).reshape(self.basis.size, 3)
        with single_threaded():
            self._solve()

    def set_base(self, base: BaseMap | None, *, under: bool = False) -> None:
        """Start from a full-resolution HDRI: its lobe projection becomes the prior and the
        rest of it the fixed layer (base/layer.py), shaded exactly and exported as loaded.
        None drops the base (the prior stays as it is)."""
        self.base = base
        with self._fixed_lock:
            self._fixed.clear()
        if base is not None:  # under: the lobes held under B (base/layer.projection_under)
            self.solver.prior = (projection_under if under else base_projection)(base,
                                                                                 self.basis)
        self._rebuild()  # the strokes' targets depend on the base

    # -- placed lights -----------------------------------------------------------------
    def add_light(self, light_id: str, light: Light, *, name: str = "",
                  hidden: bool = False, match: bool = False) -> F64:
        """Add (or replace, by id) a placed light, in the environment's frame, and re-solve:
        the strokes solve for what the lights do not already give (``match``: and for the
        light's radiance, lights/matching.py)."""
        self.lights[light_id] = PlacedLight(light, name, hidden, match)
        return self._lights_changed()

    def update_light(self, light_id: str, **changes: Any) -> F64:
        """Change a light's fields (Light's), ``name``, ``hidden`` or ``match``, and
        re-solve."""
        if light_id not in self.lights:
            raise StrokeError(f"no light with id {light_id!r}")
        placed = self.lights[light_id]
        own = {k: changes.pop(k) for k in ("name", "hidden", "match") if k in changes}
        light = dataclasses.replace(placed.light, **changes) if changes else placed.light
        self.lights[light_id] = dataclasses.replace(placed, light=light, **own)
        return self.coefficients if set(own) <= {"name"} and not changes else (
            self._lights_changed())

    def remove_light(self, light_id: str) -> F64:
        if self.lights.pop(light_id, None) is None:
            raise StrokeError(f"no light with id {light_id!r}")
        return self._lights_changed()

    def placed_light(self, method: str, point: F64, normal: F64, eye: F64,
                     **shape: Any) -> Light:
        """A light placed from a clicked surface point as it shows now (envpaint.lights
        .place: reflection, illumination or rim), returned in the environment's frame."""
        x, y, z = (float(c) for c in place(method, point, normal, eye=eye))
        world = Light(centre=(x, y, z), **shape)
        return rotated(world, euler_matrix(self.rotation).T)

    def shown_lights(self, angles: F64 | None = None) -> list[Light]:
        """The lights not hidden, as they show under rotation ``angles`` (the design's)."""
        r = euler_matrix(self.rotation if angles is None else np.asarray(angles, np.float64))
        return [rotated(p.light, r) for p in self.lights.values() if not p.hidden]

    def _lights_changed(self) -> F64:
        with self._fixed_lock:
            self._fixed.clear()
        self._rebuild()
        return self.coefficients

    def _layer_map(self, lights: list[Light]) -> tuple[BaseMap, F64]:
        """The map the fixed layer reads (the base, with ``lights`` drawn into it) and the
        lobes it takes off (the base's projection; none without a base)."""
        base = self.base
        if not lights:
            assert base is not None
            return base, self.solver.prior
        from envpaint.lights import add_lights

        if base is None:
            image = np.zeros((LIGHTS_WIDTH // 2, LIGHTS_WIDTH, 3), np.float32)
            add_lights(image, lights, "mitsuba")
            return BaseMap(image, "mitsuba"), np.zeros_like(self.solver.prior)
        image = base.image.copy()
        add_lights(image, lights, base.preset)
        return BaseMap(image, base.preset, source=base.source), self.solver.prior

    def fixed_at(self, angles: F64 | None = None, *, solving: bool = False
                 ) -> FixedShading | None:
        """The fixed layer's shading (the base's detail and the placed lights) under
        rotation ``angles`` (the design's if None); None when there is neither. Built once
        per rotation and lights (a few are kept). ``solving``: without the matched lights
        (the strokes' targets; the solve finds them)."""
        lights = tuple((i, p.light) for i, p in self.lights.items()
                       if not p.hidden and not (solving and i in self.matched))
        if self.base is None and not lights:
            return None
        angles = self.rotation if angles is None else np.asarray(angles, np.float64)
        key = (tuple(float(a) for a in angles), lights)
        with self._fixed_lock:
            if key not in self._fixed:
                if len(self._fixed) >= 4:
                    self._fixed.pop(next(iter(self._fixed)))
                image, lobes = self._layer_map([light for _, light in lights])
                layer = FixedLayer(image, self.basis, lobes, euler_matrix(angles))
                self._fixed[key] = FixedShading(self.transfer, layer, self.caster,
                                                bounces=self.bounces,
                                                bounce_matrix=self._bounce_matrix)
            return self._fixed[key]

    @property
    def fixed(self) -> FixedShading | None:
        """The fixed-layer shading at the design's rotation (None without a base)."""
        return self.fixed_at()

    @cached_property
    def _bounce_matrix(self) -> sp.csr_matrix | None:
        t = self.transfer
        if t.hits is None or not self.bounces:
            return None
        return bounce_matrix(self.scene, t.blocked, t.hits, t.directions)

    @property
    def lighting(self) -> F64:
        """The displayed lights (n, 3): the solved coefficients under the current rotation."""
        return self.rotated(self.coefficients, self.rotation)

    def rotated(self, coeffs: F64, angles: F64) -> F64:
        """P(R(angles)) coeffs; the last operator is kept, since it is asked for repeatedly."""
        if not np.any(angles):
            return coeffs
        key = tuple(float(a) for a in angles)
        if self._rotation_operator[0] != key:
            self._rotation_operator = (key, self.basis.rotation_operator(euler_matrix(angles)))
        return self._rotation_operator[1] @ coeffs

    def set_settings(self, settings: SolverSettings) -> None:
        self.solver.settings = settings
        self._rebuild()

    # -- strokes ----------------------------------------------------------------------
    @cached_property
    def caster(self) -> RayCaster:
        """Embree queries over the scene (stroke visibility, camera rays)."""
        return RayCaster(self.scene.vertices, self.scene.faces)

    @cached_property
    def _tree(self) -> cKDTree:
        return cKDTree(self.scene.vertices)

    def constraints(self, stroke: Stroke) -> tuple[NDArray[np.int64], F64]:
        """The vertices a stroke covers and their falloff weights."""
        return coverage(stroke, self.scene, self.caster, self._tree)

    def _contribution(self, stroke: Stroke) -> Contribution | None:
        """The stroke's share of the normal equations (None: it covers nothing); the
        refinement, if any, gets its rows too."""
        if self.matched != self._matching():
            self._rebuild()  # the lights were changed in place
        ids, falloff = self.constraints(stroke)
        if len(ids) == 0:
            return None
        rows = self.transfer.rows(ids, stroke.eye)
        if np.any(stroke.rotation):
            rows = np.einsum("mjc,jk->mkc", rows,
                             self.basis.rotation_operator(euler_matrix(stroke.rotation)))
        w_brush = brush_weights(rows, self.transfer.front(ids), stroke.brush)
        targets = np.broadcast_to(stroke.color, (len(ids), 3))
        fixed = self.fixed_at(stroke.rotation, solving=True)
        if fixed is not None:  # the lobes are to add what the base does not already give
            targets = targets - fixed.radiance(ids, stroke.eye)
        if self.refinement is not None:
            self.refinement.add(stroke.id, ids=ids, falloff=falloff, eye=stroke.eye,
                                brush=stroke.brush, coarse_rows=rows, targets=targets,
                                strength=stroke.strength, locked=stroke.locked,
                                rotation=euler_matrix(stroke.rotation))
        if self.matched:
            seen = matching.facing(self.scene.normals[ids], [self.lights[i].light for i in
                                   self.matched], euler_matrix(stroke.rotation))
            rows, w_brush = matching.with_columns(rows, w_brush, self._matched_projections(),
                                                  seen)
        return Contribution.build(rows, targets, falloff, w_brush, self.solver.settings.mode,
                                  strength=stroke.strength, locked=stroke.locked,
                                  extra=len(self.matched))

    def add_stroke(self, stroke: Stroke) -> F64:
        """Add (or replace, by id) a stroke and re-solve. Returns the new coefficients."""
        with single_threaded():
            part = self._contribution(stroke) if stroke.solved else None
            self.strokes[stroke.id] = stroke
            if part is None:
                self._drop(stroke.id)
            else:
                self.solver.add(stroke.id, part)
            self._solve()
        return self.coefficients

    def update_stroke(self, stroke_id: str, **changes: Any) -> F64:
        """Change a stroke's colour, brush, points, radius, visibility, strength, lock,
        name or orphaned flag, and re-solve (a new name alone needs no solve)."""
        if stroke_id not in self.strokes:
            raise StrokeError(f"no stroke with id {stroke_id!r}")
        if set(changes) <= {"name"}:
            self.strokes[stroke_id] = dataclasses.replace(self.strokes[stroke_id], **changes)
            return self.coefficients
        return self.add_stroke(dataclasses.replace(self.strokes[stroke_id], **changes))

    def remove_stroke(self, stroke_id: str) -> F64:
        if self.strokes.pop(stroke_id, None) is None:
            raise StrokeError(f"no stroke with id {stroke_id!r}")
        with single_threaded():
            self._drop(stroke_id)
            self._solve()
        return self.coefficients

    def _drop(self, stroke_id: str) -> None:
        if stroke_id in self.solver.keys:
            self.solver.remove(stroke_id)
        if self.refinement is not None:
            self.refinement.remove(stroke_id)

    def _solve(self) -> None:
        """coefficients, the matched lights' radiance (and the refined lights, when a
        stroke asked for fine lobes)."""
        if self.matched != self._matching():
            self._rebuild()  # the lights were changed in place
            return
        if self.refinement is None or len(self.refinement.active) == 0:
            self.solver.extra = matching.radiances(self.lights, self.matched)
            x, self.fine = self.solver.solve(), None
            self.coefficients = x[: self.basis.size]
            matching.apply(self.lights, self.matched, x[self.basis.size :])
            return
        solution = self.refinement.solve(self.solver, wait=self.wait_for_tables)
        self.coefficients = solution.coarse
        self.fine = solution if len(solution.fine) else None

    @property
    def refinement_waiting(self) -> bool:
        """The lights are the coarse solve alone while a fine table is being built."""
        return self.refinement is not None and self.refinement.waiting

    @property
    def refinement_due(self) -> bool:
        """The table the last solve did not wait for is built: ``refine_now`` shows it."""
        return self.refinement_waiting and self.refinement is not None and self.refinement.ready

    def refine_now(self) -> F64:
        """Solve again with the refinement (after ``refinement_due``); the coefficients."""
        with single_threaded():
            self._solve()
        return self.coefficients

    def fine_lobes(self, angles: F64 | None = None) -> tuple[F64, float, F64] | None:
        """The refined lights as shown under rotation ``angles`` (the design's): world axes
        (e, 3) R xi, sharpness and coefficients (e, 3); None without any."""
        if self.fine is None:
            return None
        r = euler_matrix(self.rotation if angles is None else np.asarray(angles, np.float64))
        return self.fine.centres @ r.T, self.fine.sharpness, self.fine.fine

    def fine_share(self, stroke_id: str) -> F64:
        """What the refined lights add to a stroke's colour (3,): its falloff-weighted mean
        fine row times the fine lights (zero without refinement)."""
        if self.fine is None or self.refinement is None:
            return np.zeros(3)
        return self.refinement.share(stroke_id, self.fine)

    def _matching(self) -> tuple[str, ...]:
        """The lights whose radiance is solved for (none with refinement on: not wired)."""
        if self.refinement is not None:
            return ()
        return tuple(i for i, p in self.lights.items() if p.match and not p.hidden)

    def _matched_projections(self) -> F64:
        """(e, n) the matched lights' lobe projections (lights/matching.py)."""
        return self._projections.of([self.lights[i].light for i in self.matched])

    @property
    def solution(self) -> F64:
        """The solve's unknowns (n + e, 3): the coefficients, then the matched lights'
        radiance inside."""
        return np.vstack([self.coefficients, matching.radiances(self.lights, self.matched)])

    def _rebuild(self) -> None:
        self.matched = self._matching()
        self.solver.extra = matching.radiances(self.lights, self.matched)
        with single_threaded():  # small solves: two BLAS threads only contend
            self.solver.clear()
            if self.refinement is not None:
                self.refinement.clear()
            for s in list(self.strokes.values()):
                part = self._contribution(s) if s.solved else None
                if part is not None:
                    self.solver.add(s.id, part)
            self._solve()

    # -- rotation ---------------------------------------------------------------------
    def set_rotation(self, angles: F64) -> None:
        self.rotation = np.asarray(angles, dtype=np.float64).reshape(3)

    def colour_at(self, vertex: int, eye: F64, angles: F64 | None = None) -> F64:
        """Rendered colour (3,) of one vertex seen from ``eye`` under rotation ``angles``."""
        angles = self.rotation if angles is None else angles
        row = self.transfer.rows(np.array([vertex]), eye)[0]  # (n, 3)
        return np.einsum("nc,nc->c", row, self.rotated(self.coefficients, angles))

    def nearest_vertex(self, point: F64) -> int:
        return int(self._tree.query(np.asarray(point, dtype=np.float64))[1])

    def drag(self, v0: F64, v1: F64, eye: F64, *, epsilon: float = 0.05) -> DragSolver:
        """A drag from surface point v0 to v1 (section 4.3): call ``step``/``run`` on it,
        then ``set_rotation(solver.angles)``. The target is the colour at v0 now."""
        target = self.colour_at(self.nearest_vertex(v0), eye)
        row = self.transfer.rows(np.array([self.nearest_vertex(v1)]), eye)[0]
        xi, lam, coeffs = self.basis.centres, self.basis.sharpness, self.coefficients
        # colour = row . (Gram^-1 B(R) l) = u . (B(R) l) with u = Gram^-1 row, solved once;
        # B_ij = f(xi_i . R xi_j), so dB_ij/dJ_k = f'(.) xi_i . (dR/dJ_k) xi_j.
        u = self.basis.solve_gram(row)

        def evaluate(angles: F64) -> tuple[F64, F64]:
            f, slope = product_integral_slope(xi @ euler_matrix(angles) @ xi.T, lam)
            colour = np.einsum("nc,nc->c", u, f @ coeffs)
            jac = np.stack([np.einsum("nc,nc->c", u, (slope * (xi @ d @ xi.T)) @ coeffs)
                            for d in euler_derivatives(angles)], axis=1)
            return colour, jac

        return DragSolver(evaluate, target, self.rotation.copy(), epsilon=epsilon)

    # -- output -----------------------------------------------------------------------
    def radiance(self, eye: F64, ids: NDArray[np.int64] | None = None) -> F64:
        """Per-vertex outgoing radiance (m, 3) towards ``eye`` under the displayed lights
        (and the base's fixed layer)."""
        every = np.arange(self.scene.n_vertices) if ids is None else np.asarray(ids, np.int64)
        fixed = self.fixed
        if fixed is None:
            out = self.transfer.radiance(self.lighting, eye, ids)
        else:  # the lobes with L - q and B's own shading: the same sum, one transfer pass
            out = self.transfer.radiance(self.lighting - fixed.layer.lobes, eye, ids)
            out += fixed.base_radiance(every, eye)
        fine = self.fine_lobes()
        if fine is not None and self.refinement is not None and self.refinement.transfer:
            for s in range(0, len(every), 4096):  # the refined lights' rows, by chunks
                rows = self.refinement.transfer.rows(every[s : s + 4096], eye, fine[0])
                out[s : s + 4096] += np.einsum("mec,ec->mc", rows, fine[2])
        return out

    def change(self, lights: F64 | None = None, angles: F64 | None = None) -> F64:
        """The coefficients to export on top of the base (n, 3): the displayed ``lights``
        (this design's if None) minus the base's rotated projection; the lights themselves
        without a base."""
        lights = self.lighting if lights is None else lights
        if self.base is None:
            return lights
        angles = self.rotation if angles is None else np.asarray(angles, np.float64)
        return lights - self.rotated(self.solver.prior, angles)

    def exporter(self, lights: F64) -> Callable[[int, str], NDArray[np.float32]]:
        """The export of these displayed lights at this rotation, as (width, preset) ->
        lat-long image, for a snapshot that outlives the design's changes."""
        from envpaint.export import environment_image

        change, base = self.change(lights), self.base
        rotation, shown, fine = euler_matrix(self.rotation), self.shown_lights(), self.fine_lobes()
        return lambda width, preset: self._with_lights(environment_image(
            self.basis, change, width, preset=preset, base=base, rotation=rotation,
            lobes=fine), preset, shown)

    @staticmethod
    def _with_lights(image: NDArray[np.float32], preset: str, lights: list[Light]
                     ) -> NDArray[np.float32]:
        """The placed lights drawn sharply into an exported map (in place)."""
        if lights:
            from envpaint.lights import add_lights

            add_lights(image, lights, preset)
        return image

    def environment_at(self, dirs: F64) -> F64:
        """The displayed environment's radiance (..., 3) at world directions (..., 3)."""
        flat = np.asarray(dirs, np.float64).reshape(-1, 3)
        out = self.basis.radiance(self.change(), flat)
        if self.base is not None:
            out += self.base.evaluate(flat, euler_matrix(self.rotation))
        for light in self.shown_lights():
            out += light_radiance(light, flat)
        fine = self.fine_lobes()
        if fine is not None:
            out += fine_radiance(flat, *fine)
        return np.maximum(out, 0.0).reshape(np.shape(dirs))

    def environment(self, width: int, height: int | None = None, *,
                    preset: str = "mitsuba") -> NDArray[np.float32]:
        """The displayed environment as a lat-long image (height, width, 3) in a host's layout."""
        from envpaint.export import environment_image

        image = environment_image(self.basis, self.change(), width, height, preset=preset,
                                  base=self.base, rotation=euler_matrix(self.rotation),
                                  lobes=self.fine_lobes())
        return self._with_lights(image, preset, self.shown_lights())


def refinement_for(design: Design, cache: ArrayCache | None) -> Refinement | None:
    """Local refinement for the design's scene (None: no material is sharper than the
    basis). With a cache, the fine level's glossy tables are built (or read) on a background
    thread as the design opens (a cached table reads back in milliseconds; a specular
    stroke that arrives while it is still being built waits for that one build, unless
    ``wait_for_tables`` is False: then it is solved coarse alone, ``refinement_due``)."""
    if scene_level(design.scene, design.basis.sharpness) is None:
        return None
    refinement = Refinement(design.scene, design.caster, design.basis.sharpness, cache=cache,
                            coarse=design.transfer, n=design.basis.size)
    if cache is not None:
        refinement.warm_in_background()
    return refinement


def constant_prior(basis: SRBFBasis, colour: tuple[float, float, float]) -> F64:
    """Coefficients (n, 3) of a constant environment of the given linear colour."""
    ones = basis.solve_gram(np.full((basis.size, 1), float(lobe_integral(basis.sharpness))))
    return ones * np.asarray(colour, dtype=np.float64)[None, :]


def project_samples(basis: SRBFBasis, dirs: NDArray, solid_angles: NDArray, values: NDArray
                    ) -> F64:
    """Non-negative least-squares (L2) coefficients (n, 3) of a sampled environment."""
    moments = basis.evaluate(dirs).T @ (np.asarray(solid_angles)[:, None] * values)
    return solve_nonnegative(basis.gram, moments)
