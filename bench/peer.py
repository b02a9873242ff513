"""Target matching (the paper's user test, section 5.2) and Mitsuba 3 inverse rendering as a peer.

The ground truth is bench/sky.py's sky. Mitsuba renders the bunny on its ground under it, and
the radiance it returns at visible bunny vertices (tests/reference's probe rays, ``direct``
integrator) is the target. N of those vertices are "painted" (N = 10, 100, 1000); a separate
set of visible vertices is held out. Then, from the same constant grey start:

- envpaint gets one stroke per painted vertex (the vertex itself, the target colour, radius
  1 mm so it covers only that vertex) and solves;
- Mitsuba optimises the pixels of a lat-long ``envmap`` (Adam, clamped at 0 after each
  step) to the same N colours, with a few samples per vertex and iteration.

Both results are judged by the same renderer: Mitsuba renders envpaint's exported map and
Mitsuba's own map at the painted and at the held-out vertices, with more samples.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bench.common import EYE, Results, log, med, times
from bench.sky import box_filtered_sky, sky_image
from envpaint.design import Design
from envpaint.export import environment_image
from envpaint.materials.brdf import GGX, Lambert, Material
from envpaint.maths.blas import single_threaded
from envpaint.precompute.cache import ArrayCache
from envpaint.scene import Scene, default_scene
from envpaint.strokes import Stroke

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

MATERIALS: dict[str, tuple[Material, str]] = {  # name: (bunny material, brush)
    "Lambert 0.8": (Lambert((0.8, 0.8, 0.8)), "diffuse"),
    "GGX metal a=0.3": (GGX(alpha=0.3, kind="metal", specular=(1.0, 1.0, 1.0)), "specular"),
}
STROKE_RADIUS = 1e-3  # below the bunny's smallest vertex spacing (1.1 mm): one vertex each
START_GREY = 0.5  # envpaint's default prior; Mitsuba starts from the same constant map
GIVEN_ERROR = 0.10  # the fixed "given error" on the painted vertices (relative RMSE)


@dataclass(frozen=True)
class PeerConfig:
    counts: tuple[int, ...]  # painted vertices N
    held_out: int
    sky_width: int  # ground truth raster, and envpaint's exported raster
    target_spp: int  # per vertex, x 2 independent repeats
    judge_spp: int  # per vertex, x 2 repeats
    env_width: int  # Mitsuba's optimised map is env_width x env_width / 2
    iterations: int
    spp: int  # per vertex and iteration
    lr: float
    eval_every: int
    repeats: int  # Mitsuba runs (seeds) per case; envpaint solve timings per case
    materials: tuple[str, ...] = tuple(MATERIALS)


QUICK = PeerConfig(counts=(10, 100), held_out=300, sky_width=256, target_spp=256, judge_spp=64,
                   env_width=32, iterations=30, spp=8, lr=0.05, eval_every=10, repeats=1)
FULL = PeerConfig(counts=(10, 100, 1000), held_out=2000, sky_width=512, target_spp=1024,
                  judge_spp=256, env_width=64, iterations=150, spp=32, lr=0.05, eval_every=15,
                  repeats=2)


# -- errors ---------------------------------------------------------------------------------
def rel_rmse(ours: F64, ref: F64) -> float:
    """sqrt(mean |ours - ref|^2) / sqrt(mean |ref|^2) over vertices and channels."""
    return float(np.sqrt(np.mean((ours - ref) ** 2) / np.mean(ref**2)))


def psnr(ours: F64, ref: F64, peak: float) -> float:
    mse = float(np.mean((ours - ref) ** 2))
    return float("inf") if mse == 0 else float(10.0 * np.log10(peak * peak / mse))


@dataclass
class Scores:
    """Errors of one solution on the painted (``target``) and the held-out vertices."""

    target_rmse: float
    held_rmse: float
    target_psnr: float
    held_psnr: float

    @classmethod
    def of(cls, pred: F64, ref: F64, painted: I64, held: I64, peak: float) -> Scores:
        return cls(rel_rmse(pred[painted], ref[painted]), rel_rmse(pred[held], ref[held]),
                   psnr(pred[painted], ref[painted], peak), psnr(pred[held], ref[held], peak))


# -- Mitsuba pieces -------------------------------------------------------------------------
class Judge:
    """Mitsuba's radiance towards EYE at fixed vertices, for any lat-long map (H, W, 3).

    One ``mi.Scene`` per map resolution; a new map of a seen resolution only replaces the
    emitter's data (taken from an ``envmap`` Mitsuba builds from the image, so its padding
    is Mitsuba's own).
    """

    def __init__(self, ms: Any, scene: Scene, ids: I64, spp: int) -> None:
        self.ms, self.scene, self.spp = ms, scene, spp
        self.rays = ms.probe_rays(scene, ids, EYE)
        self.integrator = ms.direct_integrator(emitter_samples=1, bsdf_samples=1)
        self._scenes: dict[tuple[int, int], Any] = {}

    def scene_for(self, image: NDArray) -> Any:
        import mitsuba as mi

        key = image.shape[:2]
        if key not in self._scenes:
            msc = self.ms.mitsuba_scene(self.scene, image)
            hit = self.ms.hit_distances(msc, self.rays)
            missed = int(np.sum(np.abs(hit - self.rays.offset) > 1e-2 * self.rays.offset))
            if missed:
                raise RuntimeError(f"{missed} probe rays miss their target face")
            self._scenes[key] = msc
            return msc
        msc = self._scenes[key]
        params = mi.traverse(msc)
        params["environment.data"] = emitter_data(self.ms, image)
        params.update()
        return msc

    def __call__(self, image: NDArray, *, seed: int = 0, spp: int | None = None
                 ) -> tuple[F64, F64]:
        msc = self.scene_for(np.asarray(image, dtype=np.float32))
        return self.ms.trace_radiance(msc, self.integrator, self.rays, spp=spp or self.spp,
                                      repeats=2, seed=seed)


def emitter_data(ms: Any, image: NDArray) -> Any:
    """The texture tensor Mitsuba's envmap builds from a lat-long image (with its padding)."""
    import mitsuba as mi

    return mi.traverse(mi.load_dict(ms.envmap_emitter(image)))["data"]


def padding_index(ms: Any, height: int, width: int) -> NDArray[np.uint32]:
    """For each entry of the envmap's texture tensor, the flat index of the image pixel value
    it copies: found by letting Mitsuba pad an image of indices."""
    index = np.arange(height * width * 3, dtype=np.float32).reshape(height, width, 3)
    padded = np.array(emitter_data(ms, index))
    if not np.array_equal(padded, np.round(padded)):
        raise RuntimeError("Mitsuba's envmap no longer copies pixels into its texture")
    return padded.astype(np.uint32).ravel()


@dataclass
class MitsubaRun:
    """One optimisation: the clock (optimisation steps only) and judged errors along it."""

    clock: list[float] = field(default_factory=list)  # seconds after each judged iteration
    iterations: list[int] = field(default_factory=list)
    target_rmse: list[float] = field(default_factory=list)
    held_rmse: list[float] = field(default_factory=list)
    step_seconds: list[float] = field(default_factory=list)
    final: Scores | None = None
    image: NDArray | None = None

    def time_to(self, error: float) -> float | None:
        """Optimisation seconds until the judged target error first fell to ``error``."""
        for t, e in zip(self.clock, self.target_rmse, strict=True):
            if e <= error:
                return t
        return None


def optimise_mitsuba(ms: Any, scene: Scene, painted_ids: I64, colours: F64, cfg: PeerConfig,
                     judge: Any, seed: int) -> MitsubaRun:
    """Adam on the pixels of a env_width x env_width/2 envmap towards ``colours`` at
    ``painted_ids``; ``judge(image)`` is called every eval_every iterations (not timed)."""
    import drjit as dr
    import mitsuba as mi

    h, w = cfg.env_width // 2, cfg.env_width
    start = np.full((h, w, 3), START_GREY, np.float32)
    msc = ms.mitsuba_scene(scene, start)
    params = mi.traverse(msc)
    index = mi.UInt32(padding_index(ms, h, w))
    padded_shape = tuple(params["environment.data"].shape)
    rays = ms.probe_rays(scene, painted_ids, EYE)
    k, spp = len(painted_ids), cfg.spp
    ray = ms._ray(np.repeat(rays.origins, spp, axis=0), np.repeat(rays.directions, spp, axis=0))
    integrator = ms.direct_integrator(emitter_samples=1, bsdf_samples=1)
    target = [mi.Float(np.ascontiguousarray(colours[:, c], dtype=np.float32)) for c in range(3)]
    opt = mi.ad.Adam(lr=cfg.lr)
    opt["env"] = mi.TensorXf(start)
    run = MitsubaRun()
    elapsed = 0.0

    def upload() -> None:
        params["environment.data"] = mi.TensorXf(dr.gather(mi.Float, opt["env"].array, index),
                                                 padded_shape)
        params.update()

    sampler = mi.load_dict({"type": "independent", "sample_count": spp})
    sampler.set_samples_per_wavefront(spp)
    for it in range(1, cfg.iterations + 1):
        t0 = time.perf_counter()
        upload()
        # an opaque seed: a literal one would compile new kernels every iteration (3-5x slower)
        sampler.seed(mi.UInt32(seed * 100_003 + it), k * spp)
        spec, _, _ = integrator.sample(msc, sampler, ray)
        rgb = mi.Color3f(spec)
        loss = 0.0
        for c, comp in enumerate((rgb.x, rgb.y, rgb.z)):
            loss = loss + dr.mean(dr.square(dr.block_sum(comp, spp) / spp - target[c]))
        dr.backward(loss / 3.0)
        opt.step()
        opt["env"] = dr.maximum(opt["env"], 0.0)
        dr.eval(opt["env"])
        dr.sync_thread()
        step = time.perf_counter() - t0
        run.step_seconds.append(step)
        elapsed += step
        if it % cfg.eval_every == 0 or it == cfg.iterations:
            image = np.array(opt["env"], dtype=np.float32).reshape(h, w, 3)
            pred = judge(image, it)
            run.clock.append(elapsed)
            run.iterations.append(it)
            run.target_rmse.append(pred[0])
            run.held_rmse.append(pred[1])
            run.image = image
    return run


# -- the experiment -------------------------------------------------------------------------
def pick_vertices(scene: Scene, counts: tuple[int, ...], held: int, seed: int = 7
                  ) -> tuple[list[I64], I64]:
    """Nested painted sets (one per count) and a disjoint held-out set of visible bunny
    vertices, chosen the way tests/reference chooses its probes."""
    from tests.reference.test_mitsuba_forward import visible_vertices

    pool = visible_vertices(scene, EYE)
    pool = pool[scene.vertex_object[pool] == 0]
    rng = np.random.default_rng(seed)
    order = rng.permutation(pool)
    need = max(counts) + held
    if len(order) < need:
        raise RuntimeError(f"only {len(order)} visible bunny vertices, need {need}")
    painted = [np.sort(order[:n]) for n in counts]
    return painted, np.sort(order[max(counts) : need])


def paint(design: Design, ids: I64, colours: F64, brush: str) -> int:
    """One stroke per vertex; returns how many strokes do not constrain exactly that vertex."""
    bad = 0
    for k, (i, c) in enumerate(zip(ids, colours, strict=True)):
        stroke = Stroke(f"p{k}", brush, np.maximum(c, 0.0), [design.scene.vertices[i]],
                        STROKE_RADIUS, EYE)
        got = design.constraints(stroke)[0]
        bad += int(not (len(got) == 1 and got[0] == i))
        design.add_stroke(stroke)
    return bad


def run_peer(results: Results, cfg: PeerConfig, cache: ArrayCache) -> None:
    try:
        import mitsuba  # noqa: F401
    except ImportError:
        results.skip("peer", "Mitsuba 3 inverse rendering", "mitsuba is not installed")
        return
    from tests.reference import mitsuba_scene as ms

    variant = ms.set_variant()
    if not ms.is_vectorised():
        results.skip("peer", "Mitsuba 3 inverse rendering",
                     f"only the {variant} variant is available (needs libLLVM for llvm_ad_rgb)")
        return
    out: dict[str, Any] = {"config": cfg.__dict__, "variant": variant, "materials": {}}
    results.extra["peer"] = out
    sky = sky_image(cfg.sky_width)
    for name in cfg.materials:
        material, brush = MATERIALS[name]
        out["materials"][name] = one_material(results, ms, cfg, cache, name, material, brush,
                                              sky)


def one_material(results: Results, ms: Any, cfg: PeerConfig, cache: ArrayCache, name: str,
                 material: Material, brush: str, sky: NDArray) -> dict[str, Any]:
    from envpaint.design import project_samples
    from envpaint.io.envmap import environment_samples

    scene = default_scene(material)
    painted_sets, held = pick_vertices(scene, cfg.counts, cfg.held_out)
    every = np.concatenate([painted_sets[-1], held])  # judged vertices: all painted + held
    pos = {int(v): k for k, v in enumerate(every)}
    held_pos = np.array([pos[int(v)] for v in held])
    log(f"peer {name}: target render at {len(every)} vertices, {cfg.target_spp} x 2 spp")
    target_judge = Judge(ms, scene, every, cfg.target_spp)
    t0 = time.perf_counter()
    target, target_err = target_judge(sky, seed=1)
    target_s = time.perf_counter() - t0
    peak = float(target.max())
    judge = Judge(ms, scene, every, cfg.judge_spp)
    res: dict[str, Any] = {"brush": brush, "vertices": len(every), "peak": peak,
                           "target_seconds": target_s, "cases": {}}

    def scores(image: NDArray, painted_pos: I64, seed: int) -> Scores:
        pred, _ = judge(image, seed=seed)
        return Scores.of(pred, target, painted_pos, held_pos, peak)

    # What each representation can do at best, and the judge's own noise
    all_pos = np.arange(len(painted_sets[-1]))
    floor = scores(sky, all_pos, seed=11)
    oracle_mi = scores(box_filtered_sky(cfg.env_width), all_pos, seed=12)
    t0 = time.perf_counter()
    design = Design(scene, basis_size=162, cache=cache)
    setup_s = time.perf_counter() - t0
    dirs, omega, values = environment_samples(sky)
    best = project_samples(design.basis, dirs, omega, values)
    oracle_ep = scores(environment_image(design.basis, best, cfg.sky_width), all_pos, seed=13)
    res.update(noise=float(np.mean(target_err) / np.sqrt(np.mean(target**2))),
               judge_floor=floor.__dict__, oracle_mitsuba=oracle_mi.__dict__,
               oracle_envpaint=oracle_ep.__dict__, envpaint_setup_seconds=setup_s)
    results.add("peer", f"{name}: judge on the ground truth itself (noise floor)",
                value=f"{100 * floor.held_rmse:.2f}% rel. RMSE, {floor.held_psnr:.1f} dB",
                notes=f"target {cfg.target_spp}x2 spp, judge {cfg.judge_spp}x2 spp, "
                      f"{len(held)} held-out vertices", data={"scores": floor.__dict__})
    results.add("peer", f"{name}: the sky's own 162-light L2 projection (>= 0)",
                value=f"{100 * oracle_ep.held_rmse:.2f}% rel. RMSE, {oracle_ep.held_psnr:.1f} dB",
                notes="not a bound: the projection fits the sphere, a solve fits the "
                      "rendering", data={"scores": oracle_ep.__dict__})
    results.add("peer", f"{name}: the sky box-filtered to {cfg.env_width}x{cfg.env_width // 2}",
                value=f"{100 * oracle_mi.held_rmse:.2f}% rel. RMSE, {oracle_mi.held_psnr:.1f} dB",
                notes="not a bound either: a box filter, not the best map at this resolution",
                data={"scores": oracle_mi.__dict__})

    for n, painted in zip(cfg.counts, painted_sets, strict=True):
        painted_pos = np.array([pos[int(v)] for v in painted])
        colours = target[painted_pos]
        res["cases"][n] = case = one_case(results, ms, cfg, name, design, brush, scene, painted,
                                          painted_pos, colours, held_pos, target, peak, judge)
        case["painted"] = n
    return res


def one_case(results: Results, ms: Any, cfg: PeerConfig, name: str, base: Design, brush: str,
             scene: Scene, painted: I64, painted_pos: I64, colours: F64, held_pos: I64,
             target: F64, peak: float, judge: Judge) -> dict[str, Any]:
    n = len(painted)
    d = Design(scene, transfer=base.transfer)
    bad = paint(d, painted, colours, brush)

    def solve() -> None:  # every stroke's rows and normal equations, one solve, the raster
        d.set_settings(d.solver.settings)
        d.environment(cfg.sky_width)

    with single_threaded():  # as Design.add_stroke solves (set_settings does not; see notes)
        solve_s = times(solve, max(3, cfg.repeats), warmup=1)
    image = d.environment(cfg.sky_width)
    ours = Scores.of(judge(image, seed=21)[0], target, painted_pos, held_pos, peak)
    model = rel_rmse(d.radiance(EYE, painted), colours)
    label = f"{name}, N={n}"
    results.add("peer", f"{label}: envpaint solve ({brush} brush, 162 lights)", solve_s,
                value=f"{1e3 * med(solve_s):.1f} ms", notes=(
                    f"painted {100 * ours.target_rmse:.1f}% / held-out "
                    f"{100 * ours.held_rmse:.1f}% rel. RMSE; PSNR {ours.target_psnr:.1f} / "
                    f"{ours.held_psnr:.1f} dB; envpaint's own render of the painted vertices "
                    f"{100 * model:.1f}% off the target" + (f"; {bad} strokes not 1 vertex"
                                                             if bad else "")),
                data={"scores": ours.__dict__, "model_rmse": model})

    def judge_run(image: NDArray, it: int) -> tuple[float, float]:
        pred, _ = judge(image, seed=1000 + it)
        return rel_rmse(pred[painted_pos], target[painted_pos]), \
            rel_rmse(pred[held_pos], target[held_pos])

    runs = []
    for r in range(cfg.repeats):
        log(f"peer {label}: Mitsuba run {r + 1}/{cfg.repeats}")
        run = optimise_mitsuba(ms, scene, painted, colours, cfg, judge_run, seed=r)
        pred, _ = judge(run.image, seed=31 + r)
        run.final = Scores.of(pred, target, painted_pos, held_pos, peak)
        runs.append(run)
    final = {k: med([getattr(r.final, k) for r in runs if r.final]) for k in Scores.__annotations__}
    steady = [s for r in runs for s in r.step_seconds[1:]]
    compile_s = [r.step_seconds[0] for r in runs]
    reach = [r.time_to(ours.target_rmse) for r in runs]
    reached = [t for t in reach if t is not None]
    total = [sum(r.step_seconds) for r in runs]
    reach_note = (f"reached envpaint's painted error ({100 * ours.target_rmse:.1f}%) after "
                  f"{med(reached):.2f} s = {med(reached) / med(solve_s):,.0f}x envpaint's solve"
                  if len(reached) == len(runs) else
                  f"did not reach envpaint's painted error ({100 * ours.target_rmse:.1f}%) in "
                  f"{cfg.iterations} iterations in {len(reach) - len(reached)} of {len(runs)} runs")
    results.add("peer", f"{label}: Mitsuba Adam, {cfg.env_width}x{cfg.env_width // 2} map, "
                        f"{cfg.iterations} it x {cfg.spp} spp", total, repeats=len(runs),
                notes=(f"painted {100 * final['target_rmse']:.1f}% / held-out "
                       f"{100 * final['held_rmse']:.1f}% rel. RMSE; PSNR "
                       f"{final['target_psnr']:.1f} / {final['held_psnr']:.1f} dB; "
                       f"{1e3 * med(steady):.1f} ms per iteration (first, with JIT: "
                       f"{med(compile_s):.2f} s); {reach_note}; held-out error ratio "
                       f"Mitsuba/envpaint {final['held_rmse'] / ours.held_rmse:.2f}"),
                data={"final": final, "time_to_envpaint": reach, "step_median": med(steady),
                      "time_to_given": [r.time_to(GIVEN_ERROR) for r in runs]})
    return {"envpaint": {"solve_seconds": solve_s, "scores": ours.__dict__, "model_rmse": model,
                         "bad_strokes": bad, "image": image},
            "mitsuba": {"runs": [{"clock": r.clock, "iterations": r.iterations,
                                  "target_rmse": r.target_rmse, "held_rmse": r.held_rmse,
                                  "total_seconds": sum(r.step_seconds),
                                  "final": r.final.__dict__ if r.final else None}
                                 for r in runs],
                        "final": final, "step_median": med(steady),
                        "first_step": med(compile_s), "time_to_envpaint": reach,
                        "time_to_given": [r.time_to(GIVEN_ERROR) for r in runs],
                        "image": runs[-1].image}}

