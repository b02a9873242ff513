"""The benchmark document (markdown) and its plots (matplotlib PNG), from one run's Results."""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from bench.common import Results, Row, fmt_s, med

TITLES = {
    "limits": "Machine limits",
    "precompute": "Precompute",
    "tables": "Glossy tables per material",
    "solve": "Solve from scratch",
    "stroke": "One more stroke (the painting loop)",
    "rotation": "Rotation (section 4.3 drag)",
    "forward": "Forward render per frame",
    "export": "Export",
    "base": "Base HDRI at full resolution (issue 14)",
    "composite": "Composite into a photo",
    "peer": "Target matching and the Mitsuba 3 peer",
}

#: the paper's own figures (Okabe et al. 2007, Japanese version in /work/shared/seed)
PAPER = {
    "precompute_s": 120.0,  # "a few minutes" (数分間の前計算): read as >= 2 minutes
    "solve_s": (1.0, 5.0),  # 1 to 5 s per solve at 162 L-SRBFs (162個のL-SRBFあたり1~5秒)
    "tsai_shih_s": 24 * 3600.0,  # Tsai and Shih: 24 h for a 50,000-vertex scene
}


# -- helpers ---------------------------------------------------------------------------------
def jsonable(x: Any) -> Any:
    """Results.extra without large arrays (images), with numpy scalars as Python numbers."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist() if x.size <= 64 else f"<array {x.shape}>"
    if isinstance(x, np.generic):
        return x.item()
    return x


def find(results: Results, section: str, **match: Any) -> Row | None:
    for r in results.section(section):
        if all(r.data.get(k) == v for k, v in match.items()) and not r.skipped:
            return r
    return None


#: wording of rows as an earlier bench/ measured and worded them, and now
WORDING = {"envpaint's representation limit":
           "not a bound: the projection fits the sphere, a solve fits the rendering",
           "the Mitsuba map's representation limit":
           "not a bound either: a box filter, not the best map at this resolution",
           "best 162-light fit of the sky (L2 projection, >= 0)":
           "the sky's own 162-light L2 projection (>= 0)",
           " (no rotation gives the start colour at the end point)": " without reaching tol"}


def table(rows: list[Row]) -> str:
    head = ["measurement", "median", "runs", "target", "", "notes"]
    out = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for r in rows:
        target = f"<= {fmt_s(r.target_s)}" if r.target_s is not None else ""
        status = r.status if r.status in ("PASS", "MISS") else ""
        notes, what = r.notes, r.what
        for old, new in WORDING.items():
            what, notes = what.replace(old, new), notes.replace(old, new)
        cells = [what, r.shown(), r.repeats if r.seconds else "", target, status, notes]
        out.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    return "\n".join(out)


def ratio(a: float | None, b: float | None) -> str:
    if a is None or b is None or not (math.isfinite(a) and math.isfinite(b)) or b == 0:
        return "n/a"
    r = a / b
    return f"{r:,.0f}x" if r >= 10 else f"{r:.2f}x"


# -- plots -----------------------------------------------------------------------------------
def plots(results: Results, folder: Path) -> dict[str, Path]:
    """Write the PNGs that this run has data for; returns {name: path}."""
    import matplotlib

    matplotlib.use("Agg")
    folder.mkdir(parents=True, exist_ok=True)
    out: dict[str, Path] = {}
    for name, fn in (("precompute", _plot_precompute), ("solve", _plot_solve),
                     ("peer_convergence", _plot_convergence), ("peer_psnr", _plot_psnr),
                     ("peer_maps", _plot_maps)):
        fig = fn(results)
        if fig is None:
            continue
        path = folder / f"{name}.png"
        fig.savefig(path, dpi=110, bbox_inches="tight", metadata={"Software": None})
        import matplotlib.pyplot as plt

        plt.close(fig)
        out[name] = path
    return out


def _plain(*axes: Any) -> None:
    """Plain numbers on log axes (no 10^x mantissas)."""
    from matplotlib.ticker import FormatStrFormatter, NullFormatter

    for ax in axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log":
                axis.set_major_formatter(FormatStrFormatter("%g"))
                axis.set_minor_formatter(NullFormatter())


def _plot_precompute(results: Results) -> Any:
    import matplotlib.pyplot as plt

    size = [r for r in results.section("precompute") if r.data.get("sweep") == "size"]
    bound = [r for r in results.section("precompute") if r.data.get("sweep") == "bound"]
    ks = [r for r in results.section("precompute")
          if r.data.get("sweep") in ("samples", "size") and r.data.get("vertices") ==
          (size[min(1, len(size) - 1)].data["vertices"] if size else None)]
    if not size:
        return None
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    n = [r.data["vertices"] for r in size]
    a.plot(n, [r.median for r in size], "o-", label="precompute (wall, 2 threads)")
    a.plot([r.data["vertices"] for r in bound], [r.median for r in bound], "s--",
           label="ray casting alone (same rays)")
    a.plot(n, [5.0 * v / 1e5 for v in n], ":", color="grey", label="target 5 s per 100k")
    a.set(xlabel="scene vertices", ylabel="seconds", title="Precompute against scene size, K=256")
    a.set_xscale("log")
    a.set_yscale("log")
    a.legend(fontsize=8)
    for r in size:
        a.annotate(f"{r.data['rays'] / r.median / 1e6:.1f} Mrays/s",
                   (r.data["vertices"], r.median), fontsize=7, xytext=(4, -10),
                   textcoords="offset points")
    ks = sorted(ks, key=lambda r: r.data["samples"])
    if ks:
        b.plot([r.data["samples"] for r in ks], [r.median for r in ks], "o-")
        b.set(xlabel="visibility samples per hemisphere K", ylabel="seconds",
              title=f"Precompute against K, N={ks[0].data['vertices']:,}")
        b.set_xscale("log", base=2)
        errs = {r.data["samples"]: r.data["error"] for r in results.section("precompute")
                if "error" in r.data}
        if errs:
            c = b.twinx()
            c.plot(list(errs), [100 * e for e in errs.values()], "s--", color="C3")
            c.set_ylabel("D: mean abs. difference to the largest K (%)", color="C3")
    _plain(a, b)
    fig.tight_layout()
    return fig


def _plot_solve(results: Results) -> Any:
    import matplotlib.pyplot as plt

    rows = [r for r in results.section("solve") if "total" in r.data]
    if not rows:
        return None
    fig, ax = plt.subplots(figsize=(7, 4.5))
    keys = sorted({(r.data["lights"], r.data["mode"]) for r in rows})
    for k, (n, mode) in enumerate(keys):
        sel = sorted((r for r in rows if (r.data["lights"], r.data["mode"]) == (n, mode)),
                     key=lambda r: r.data["constraints"])
        ax.plot([r.data["constraints"] for r in sel], [r.median for r in sel],
                "o-" if mode == "prior" else "s--", color=f"C{k // 2}",
                label=f"{n} lights, {mode}")
    lo, hi = PAPER["solve_s"]
    ax.axhspan(lo, hi, color="grey", alpha=0.2, label="paper: 1-5 s per solve, 162 lights")
    ax.set(xscale="log", yscale="log", xlabel="constrained vertices", ylabel="seconds",
           title="Constraints -> lights (rows + normal equations + solve)")
    ax.legend(fontsize=8)
    _plain(ax)
    return fig


def _peer(results: Results) -> dict[str, Any] | None:
    peer = results.extra.get("peer")
    return peer if peer and peer.get("materials") else None


def _plot_convergence(results: Results) -> Any:
    import matplotlib.pyplot as plt

    peer = _peer(results)
    if peer is None:
        return None
    mats = list(peer["materials"].items())
    fig, axes = plt.subplots(1, len(mats), figsize=(7.5 * len(mats), 4.2), squeeze=False)
    for ax, (name, res) in zip(axes[0], mats, strict=True):
        for k, (n, case) in enumerate(res["cases"].items()):
            ep = case["envpaint"]
            for j, run in enumerate(case["mitsuba"]["runs"]):
                ax.plot(run["clock"], [100 * e for e in run["held_rmse"]], "-", color=f"C{k}",
                        alpha=0.8, label=f"Mitsuba, N={n} (held-out)" if j == 0 else None)
                ax.plot(run["clock"], [100 * e for e in run["target_rmse"]], ":",
                        color=f"C{k}", alpha=0.6,
                        label=f"Mitsuba, N={n} (painted)" if j == 0 else None)
            ax.plot([med(ep["solve_seconds"])], [100 * ep["scores"]["held_rmse"]], "*",
                    color=f"C{k}", markersize=14, markeredgecolor="k",
                    label=f"envpaint, N={n} (held-out)")
        ax.axhline(100 * res["oracle_envpaint"]["held_rmse"], color="k", ls="--", lw=0.8,
                   label="the sky's 162-light L2 projection")
        ax.axhline(100 * res["judge_floor"]["held_rmse"], color="grey", ls=":", lw=0.8,
                   label="judge noise floor")
        ax.set(xscale="log", yscale="log", xlabel="optimisation / solve seconds",
               ylabel="relative RMSE (%)", title=name)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
        _plain(ax)
    fig.tight_layout()
    return fig


def _plot_psnr(results: Results) -> Any:
    import matplotlib.pyplot as plt

    peer = _peer(results)
    if peer is None:
        return None
    mats = list(peer["materials"].items())
    fig, axes = plt.subplots(1, len(mats), figsize=(5 * len(mats), 4), squeeze=False)
    for ax, (name, res) in zip(axes[0], mats, strict=True):
        ns = list(res["cases"])
        for who, style in (("envpaint", "o-"), ("mitsuba", "s--")):
            for where, colour in (("target", "C0"), ("held", "C1")):
                ys = [(c["envpaint"]["scores"] if who == "envpaint" else c["mitsuba"]["final"])
                      [f"{where}_psnr"] for c in res["cases"].values()]
                ax.plot(ns, ys, style, color=colour,
                        label=f"{who}, {'painted' if where == 'target' else 'held-out'}")
        ax.axhline(res["oracle_envpaint"]["held_psnr"], color="k", ls="--", lw=0.8,
                   label="the sky's 162-light L2 projection")
        ax.set(xscale="log", xlabel="painted vertices N", ylabel="PSNR (dB)", title=name)
        ax.legend(fontsize=7)
        _plain(ax)
    fig.tight_layout()
    return fig


def _plot_maps(results: Results) -> Any:
    import matplotlib.pyplot as plt

    from bench.sky import sky_image

    peer = _peer(results)
    if peer is None:
        return None
    name, res = next(iter(peer["materials"].items()))
    n, case = list(res["cases"].items())[-1]
    sky = sky_image(peer["config"]["sky_width"])
    images = [("ground truth sky", sky), (f"envpaint, N={n} ({name})", case["envpaint"]["image"]),
              (f"Mitsuba Adam, N={n} ({name})", case["mitsuba"]["image"])]
    fig, axes = plt.subplots(1, 3, figsize=(14, 2.8))
    for ax, (title, img) in zip(axes, images, strict=True):
        shown = np.clip(np.asarray(img) / 2.0, 0, 1) ** (1 / 2.2)  # exposure -1, gamma 2.2
        ax.imshow(shown, interpolation="nearest")
        ax.set_title(title, fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    return fig


# -- the document ----------------------------------------------------------------------------
def markdown(results: Results, facts: dict[str, str], mode: str, elapsed: float,
             plots_: dict[str, Path], doc: Path | None) -> str:
    def img(name: str, alt: str) -> str:
        if name not in plots_:
            return ""
        rel = os.path.relpath(plots_[name], doc.parent) if doc else str(plots_[name])
        return f"\n![{alt}]({rel})\n"

    lines = ["# envpaint benchmarks", "",
             f"Generated by `python bench/run.py{' --quick' if mode == 'quick' else ''} "
             f"--write` ({mode} mode); do not edit by hand. See `bench/README.md` for what each "
             "row measures. Every figure is the median of the runs in its row, and every ratio "
             "compares figures from this same run.", "", "## The machine", ""]
    lines += [f"- {k}: {v}" for k, v in facts.items()]
    loads = "; ".join(f"{label} {', '.join(f'{x:.2f}' for x in la)}"
                      for label, la in results.loads)
    lines += [f"- load average (1, 5, 15 min): {loads}",
              f"- total wall time {elapsed:.0f} s; by section: " + ", ".join(
                  f"{k} {v:.0f} s" for k, v in results.extra.get("section_seconds", {}).items()),
              "", "The machine is shared: a load average above the core count means other work "
              "competed for the cores, and absolute figures are then pessimistic; the ratios "
              "are measured side by side and hold up better.", ""]
    lines += [*headline(results), "", *biggest_costs(results), ""]
    for section, title in TITLES.items():
        rows = results.section(section)
        if not rows:
            continue
        lines += [f"## {title}", "", table(rows), ""]
        if section == "precompute":
            lines.append(img("precompute", "precompute against scene size and samples"))
        elif section == "solve":
            lines += ["The figure is the median over runs of rows + normal equations + solve; "
                      "the notes give each part's own median, so when load spikes hit different "
                      "parts in different runs, the parts add up to less than the figure. "
                      "Constraints are eye-facing vertices of `default_scene()` seen from the "
                      "bench eye, their targets the vertices' colours under the bench sky.", ""]
            lines.append(img("solve", "solve time against constraints"))
        elif section == "peer":
            lines += peer_tables(results)
            lines.append(img("peer_convergence", "error against time, envpaint and Mitsuba"))
            lines.append(img("peer_psnr", "PSNR against painted vertices"))
            lines.append(img("peer_maps", "the ground truth and the two solutions"))
            lines += peer_method(results)
    return "\n".join(lines).rstrip() + "\n"


def headline(results: Results) -> list[str]:
    out = ["## Headline figures, against the paper and the machine", ""]
    size = sorted((r for r in results.section("precompute") if r.data.get("sweep") == "size"),
                  key=lambda r: r.data["vertices"])
    bounds = {r.data["vertices"]: r for r in results.section("precompute")
              if r.data.get("sweep") == "bound"}
    peak = max((r.data["rays"] / r.median for r in bounds.values()), default=None)
    for r in size:
        n, rays = r.data["vertices"], r.data["rays"]
        bound = rays / peak if peak else None
        out.append(f"- **Precompute, {n:,} vertices, {r.data.get('bounces', 0)} bounces**: "
                   f"{fmt_s(r.median)}; the paper's \"a few "
                   f"minutes\" (taken as {PAPER['precompute_s']:.0f} s) is "
                   f"{ratio(PAPER['precompute_s'], r.median)} that; Tsai and Shih's 24 h for "
                   f"50k vertices is {ratio(PAPER['tsai_shih_s'] * n / 5e4, r.median)} it "
                   f"(scaled to N). Ray-casting bound (these {rays:,} rays at the best measured "
                   f"{peak / 1e6 if peak else float('nan'):.1f} Mrays/s): "
                   f"{fmt_s(bound) if bound else 'n/a'}, {ratio(r.median, bound)} below the "
                   "precompute.")
    lim = find(results, "limits", flops=162**3 / 3 + 2 * 2 * 162 * 162 * 3)
    gemm = [r for r in results.section("limits") if "gflops" in r.data]
    for mode in ("paper", "prior"):
        r = find(results, "solve", lights=162, constraints=1000, mode=mode)
        if r:
            lo, hi = PAPER["solve_s"]
            out.append(f"- **Solve, 162 lights, 1,000 constraints, {mode}**: {fmt_s(r.median)} "
                       f"(of which the solve {fmt_s(r.data['solve'])}); the paper's 1-5 s per "
                       f"solve is {ratio(lo, r.median)}-{ratio(hi, r.median)} that.")
    if lim and gemm:
        best = max(g.data["gflops"] for g in gemm)
        out.append(f"- **Machine limit of a 162x162 solve**: {fmt_s(lim.median)} at "
                   f"{lim.data['flops'] / lim.median / 1e9:.2f} GFLOP/s; at this machine's "
                   f"best measured {best:.0f} GFLOP/s the {lim.data['flops'] / 1e6:.1f} MFLOP "
                   f"would take {fmt_s(lim.data['flops'] / best / 1e9)}: a system this small is "
                   "bound by call overhead, not by flops.")
    for section in ("stroke", "rotation", "export"):
        for r in results.section(section):
            if r.target_s is not None:
                out.append(f"- **{r.what}**: {fmt_s(r.median)} (target {fmt_s(r.target_s)}, "
                           f"{r.status})")
    for r in results.section("forward"):
        if "glossy_part" in r.data:
            continue
        out.append(f"- **{r.what}**: {r.shown()}" + (f" ({r.notes.split(';')[0]})"
                                                      if not r.skipped else ""))
    peer = _peer(results)
    if peer:
        for name, res in peer["materials"].items():
            for n, case in res["cases"].items():
                ep, mi = case["envpaint"], case["mitsuba"]
                reach = [t for t in mi["time_to_envpaint"] if t is not None]
                out.append(
                    f"- **Target matching, {name}, N={n}**: held-out error envpaint "
                    f"{100 * ep['scores']['held_rmse']:.1f}% vs Mitsuba "
                    f"{100 * mi['final']['held_rmse']:.1f}% (Mitsuba/envpaint "
                    f"{ratio(mi['final']['held_rmse'], ep['scores']['held_rmse'])}); envpaint "
                    f"solves in {fmt_s(med(ep['solve_seconds']))}, Mitsuba "
                    + (f"reaches envpaint's painted error after {fmt_s(med(reach))} "
                       f"({ratio(med(reach), med(ep['solve_seconds']))})"
                       if len(reach) == len(mi["time_to_envpaint"]) else
                       f"does not reach envpaint's painted error in "
                       f"{fmt_s(med([r['total_seconds'] for r in mi['runs']]))}") + ".")
    return out


COSTS = {  # what would cut each candidate cost (the numbers come from the run)
    "glossy_frame": "A glossy frame recomputes, for the new view, every vertex's unoccluded glossy "
                    "transfer (a trilinear table lookup per vertex and light, through "
                    "scipy.ndimage's general interpolator) and its blocked part (a dense "
                    "vertices x 2K x lights product). Shading only the vertices on screen, a "
                    "dedicated trilinear lookup in float32, and keeping each vertex's blocked "
                    "directions as a short list instead of a dense 2K row would cut it; the "
                    "browser's shader is the place for the view-dependent part.",
    "precompute_projection": "The work around the rays is the interreflection's three sparse "
                             "products S @ D (memory-bound: each bounce gathers a 648-byte row "
                             "of D per entry of S, even with the vertices renumbered along a "
                             "Morton curve), each chunk's bookkeeping (ray arrays, blocked "
                             "bits, hits, bounce rows, the exact C), its blocked @ lobes and "
                             "the BVH build. The bookkeeping and the products are loops "
                             "compiled by numba (precompute/kernels.py): numpy made a pass "
                             "over memory per operation and held the GIL between them, a "
                             "compiled loop does a chunk in one pass without it, beside the "
                             "other thread's rays, with numpy's arithmetic in its order (the "
                             "same bits). On two cores the rays leave no idle core to hide "
                             "the rest in.",
    "precompute_cast": "Ray casting is Embree's rtcIntersect1/rtcOccluded1 over single rays "
                       "through embreex, which exposes no packet or stream query; K=128 where "
                       "its accuracy suffices would halve it.",
    "precompute_tables": "The glossy table is a fixed cost per material and basis, whatever the "
                         "scene (built beside the rays, on one thread); it is cached by "
                         "material, so only a new material pays it. At 10k vertices it costs "
                         "about as much CPU as the rays.",
    "solve_large": "The normal equations cost m n^2 (constraints x lights^2) and the "
                   "non-negative solve up to n^3; keeping each stroke's part (done) makes the "
                   "painting loop pay only its own rows, and a rank-k Cholesky update per stroke "
                   "or the 642-light basis would cut the from-scratch solve.",
    "export": "The raster is one exp per pixel and light (8.4M x 162 at 4096 wide) and the "
              "write is ZIP compression of float32. A lobe of sharpness 15.9 is below 1e-6 "
              "beyond 82 degrees, so culling lobes per pixel tile would halve the raster, and "
              "HALF channels (--half) or a faster EXR compression would cut the write.",
}


def biggest_costs(results: Results) -> list[str]:
    """The three largest single waits measured in this run, each with what would cut it."""
    cands: list[tuple[float, str, str]] = []
    glossy = [r for r in results.section("forward") if "GGX" in r.what and r.seconds
              and "glossy_part" not in r.data and not r.data.get("browser")]
    split_ = [r for r in results.section("forward") if "glossy_part" in r.data]
    if glossy:
        shares = "; ".join(f"{r.data['glossy_part'].split(' (')[0]} "
                           f"{100 * r.data['share']:.0f}%" for r in split_)
        cands.append((glossy[0].median, f"glossy forward frame (numpy): "
                      f"{fmt_s(glossy[0].median)} per frame, at every view change ({shares})",
                      COSTS["glossy_frame"]))
    size = {r.data["vertices"]: r for r in results.section("precompute")
            if r.data.get("sweep") == "size"}
    bound = {r.data["vertices"]: r for r in results.section("precompute")
             if r.data.get("sweep") == "bound"}
    parts = {r.data["part"].split(" (")[0]: r for r in results.section("precompute")
             if "part" in r.data}
    at = min(size, key=lambda n: abs(n - 100_000)) if size else None
    if at is not None and at in bound:
        wall, cast = size[at].median, bound[at].median
        split_note = ", ".join(f"{k} {100 * r.data['share']:.0f}%" for k, r in parts.items())
        cands.append((cast, f"precompute, ray casting: {fmt_s(cast)} of the {fmt_s(wall)} "
                      f"precompute of {at:,} vertices (once per scene)", COSTS["precompute_cast"]))
        cands.append((wall - cast, f"precompute, everything but the rays: {fmt_s(wall - cast)} "
                      f"of the {fmt_s(wall)} at {at:,} vertices (once per scene; a "
                      f"single-threaded run splits into {split_note})",
                      COSTS["precompute_projection"] + " " + COSTS["precompute_tables"]))
    solves = [r for r in results.section("solve") if "total" in r.data]
    for n in sorted({r.data["lights"] for r in solves}):
        worst = max((r for r in solves if r.data["lights"] == n), key=lambda r: r.median)
        cands.append((worst.median, f"solve from scratch at {n} lights and "
                      f"{worst.data['constraints']:,} constraints ({worst.data['mode']}): "
                      f"{fmt_s(worst.median)}", COSTS["solve_large"]))
    exports = [r for r in results.section("export") if r.seconds]
    if exports:
        e = max(exports, key=lambda r: r.median)
        cands.append((e.median, f"export {e.data['width']} wide: {fmt_s(e.median)} "
                      f"(raster {fmt_s(e.data['raster'])}, write {fmt_s(e.data['write'])})",
                      COSTS["export"]))
    cands.sort(key=lambda c: -c[0])
    out = ["## The three biggest costs found, and what would cut each", "",
           "Ranked by the seconds measured in this run. The candidates: the numpy glossy frame, "
           "the precompute's ray casting and the rest of it (at the scene nearest 100k "
           "vertices), the largest solve from scratch at each basis size, and the largest "
           "export. The browser's glossy frame is left out: SwiftShader renders on the CPU.",
           ""]
    for k, (_, what, fix) in enumerate(cands[:3], 1):
        out.append(f"{k}. **{what}.** {fix}")
    rest = [what for _, what, _ in cands[3:]]
    if rest:
        out += ["", "Next: " + "; ".join(rest) + "."]
    return out


def peer_tables(results: Results) -> list[str]:
    peer = _peer(results)
    if peer is None:
        return []
    cfg = peer["config"]
    from bench.peer import GIVEN_ERROR

    given = f"{100 * GIVEN_ERROR:.0f}%"
    head = ["material, N", "envpaint painted / held-out", "Mitsuba painted / held-out",
            "held-out ratio Mitsuba/envpaint", "PSNR held-out envpaint / Mitsuba",
            "envpaint solve", "Mitsuba to envpaint's painted error",
            f"time to {given} painted: envpaint / Mitsuba", "Mitsuba whole run"]
    out = ["", "**Side by side** (relative RMSE as judged by Mitsuba; times from this run):", "",
           "| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for name, res in peer["materials"].items():
        for n, case in res["cases"].items():
            ep, mi = case["envpaint"], case["mitsuba"]
            es, ms_ = ep["scores"], mi["final"]
            solve_s = med(ep["solve_seconds"])
            reach = mi["time_to_envpaint"]
            got = [t for t in reach if t is not None]
            reach_s = (f"{fmt_s(med(got))} ({ratio(med(got), solve_s)})"
                       if len(got) == len(reach) else
                       f"not reached in {len(reach) - len(got)} of {len(reach)} runs")
            whole = med([r["total_seconds"] for r in mi["runs"]])
            ep_given = fmt_s(solve_s) if es["target_rmse"] <= GIVEN_ERROR else "not reached"
            mi_got = [t for t in mi["time_to_given"] if t is not None]
            mi_given = (fmt_s(med(mi_got)) if len(mi_got) == len(mi["time_to_given"]) else
                        f"not reached in {len(mi['time_to_given']) - len(mi_got)} of "
                        f"{len(mi['time_to_given'])} runs")
            out.append(f"| {name}, {n} | {100 * es['target_rmse']:.1f}% / "
                       f"{100 * es['held_rmse']:.1f}% | {100 * ms_['target_rmse']:.1f}% / "
                       f"{100 * ms_['held_rmse']:.1f}% | "
                       f"{ratio(ms_['held_rmse'], es['held_rmse'])} | "
                       f"{es['held_psnr']:.1f} / {ms_['held_psnr']:.1f} dB | {fmt_s(solve_s)} | "
                       f"{reach_s} | {ep_given} / {mi_given} | {fmt_s(whole)} "
                       f"({cfg['iterations']} it, "
                       f"{ratio(whole, solve_s)}) |")
    out += ["", f"Settings: ground truth and envpaint's exported map {cfg['sky_width']}x"
            f"{cfg['sky_width'] // 2}; Mitsuba's map {cfg['env_width']}x{cfg['env_width'] // 2}, "
            f"Adam lr {cfg['lr']}, {cfg['iterations']} iterations x {cfg['spp']} spp per vertex, "
            f"clamped at 0 after each step, {cfg['repeats']} runs (seeds) per case; target "
            f"{cfg['target_spp']}x2 spp, judge {cfg['judge_spp']}x2 spp per vertex; "
            f"{cfg['held_out']} held-out vertices; variant {peer['variant']}.", ""]
    return out


def peer_method(results: Results) -> list[str]:
    if _peer(results) is None:
        return []
    return [
        "How the comparison is made fair:",
        "- Same target: Mitsuba's render of the bunny on its ground under the procedural sky "
        "(`bench/sky.py`: sky gradient, a 3-degree sun, three coloured panels), read at visible "
        "bunny vertices by tests/reference's probe rays (`direct` integrator).",
        "- Same constraints: both get the target colours at the same N vertices, seen from the "
        "same eye; envpaint as one stroke per vertex (radius 1 mm, so one vertex each), "
        "Mitsuba as the loss (mean squared error over those vertices).",
        "- Same start: envpaint's prior and Mitsuba's first map are the same constant grey "
        "(0.5).",
        "- Same judge: both results are rendered by Mitsuba (envpaint's exported lat-long map, "
        "Mitsuba's optimised map) at the painted and at held-out vertices with more samples; "
        "the judge's noise floor is its error on the ground-truth map itself.",
        "- Time: envpaint's figure is the solve from scratch with every stroke (coverage, rows, "
        "normal equations, solve, the map raster), its precompute shown apart; Mitsuba's is "
        "the optimisation loop alone (render, backward, Adam step, clamp; the first iteration "
        "includes its JIT compilation), the judging renders excluded from both.",
        "",
    ]
