"""The browser's fixed layer (a base HDRI, issue 14; web/src/prt/fixed.ts, radiance.glsl
PRT_FIXED) in headless Chromium on SwiftShader, against the numpy model of the shader
(envpaint/viewport/shader_model.py) and the engine (SceneTransfer.radiance plus
FixedShading.radiance), per vertex; and the frame time with and without it. Two scenes
under a generated sunset whose sun the engine light-samples (FixedShading.peaks), both
with interreflection (the glossy bounce on): the example (its coat's two narrow
components sampled) and a GGX 0.15 metal bunny. Lights random, and the design's own: the
example's stroke solved on top of the sunset (L != q), the metal bunny's unpainted base
(L = q: the view is B's shading). The maps and peaks are of B, the lobes' direct glossy
light of L - q, the bounce reads the layer's diffuse light too; the coat's and the metal's
narrow components by filtered importance sampling (base/fis.py, fixed frame version 4)."""

from __future__ import annotations

import copy
import functools
import http.server
import threading
from collections.abc import Iterator
from typing import ClassVar

import numpy as np
import pytest

from envpaint.base.image import BaseMap
from envpaint.design import Design
from envpaint.materials.brdf import GGX
from envpaint.project import load_project
from envpaint.scene import default_scene
from envpaint.server.frames import encode_frame
from envpaint.viewport.fixed import fixed_payload
from envpaint.viewport.payload import scene_payload
from envpaint.viewport.shader_model import shade
from envpaint.workflow import design_from_project, example_project_path
from tests.e2e.test_prt_consistency import (
    ARGS,
    CHROMIUM,
    DIST,
    EYES,
    HARNESS,
    TARGET,
    readback,
    relative_error,
)
from tests.viewport.test_fixed import hand_peaks, sunset

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.slow,  # about 26 minutes on SwiftShader (22 the comparisons, 4 the timing)
    pytest.mark.skipif(not CHROMIUM.exists(), reason="no /usr/bin/chromium"),
    pytest.mark.skipif(not HARNESS.exists(), reason="web/dist is not built (npm run build)"),
]
ROTATION = [0.0, 0.0, 0.0]


class _Handler(http.server.SimpleHTTPRequestHandler):
    files: ClassVar[dict[str, bytes]] = {}

    def log_message(self, *args) -> None:
        pass

    def do_GET(self) -> None:
        body = self.files.get(self.path.split("?")[0])
        if body is None:
            super().do_GET()
            return
        self.send_response(200)
        self.send_header("Content-Type", "application/octet-stream")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)


@pytest.fixture(scope="module", params=["example", "metal"])
def design(request):
    if request.param == "example":
        design = design_from_project(load_project(example_project_path()))
    else:
        metal = GGX(alpha=0.15, kind="metal", specular=(1.0, 1.0, 1.0))
        design = Design(default_scene(metal), basis_size=162, samples=256)
    design.set_base(BaseMap(sunset()))
    # the case this test is for: the sun light-sampled by the bunny's narrow components
    fixed = design.fixed
    assert fixed is not None and fixed.peaks is not None
    sampled = fixed.sampled[0]
    assert sampled is not None and sampled.any()
    return design


def without_peaks(fixed):
    """``fixed`` as if nothing were light-sampled (the frame of the layer before peaks)."""
    plain = copy.copy(fixed)
    plain.peaks = None
    plain.sampled = [None if s is None else np.zeros_like(s) for s in fixed.sampled]
    return plain


@pytest.fixture(scope="module")
def frames(design):
    meta, arrays = scene_payload(design)
    fmeta, farrays = fixed_payload(design)
    scene = encode_frame({"type": "scene", "revision": 0, "gpu": meta}, arrays)
    fixed = encode_frame({"type": "fixed", "revision": 0, "rotation": ROTATION,
                          "fixed": fmeta}, farrays)
    split = copy.copy(design.fixed)
    split.fis_alpha = [None] * len(split.fis_alpha)  # the split-sum frame (version 3's)
    smeta, sarrays = fixed_payload(design, split)
    pmeta, parrays = fixed_payload(design, without_peaks(design.fixed))
    plain = encode_frame({"type": "fixed", "revision": 0, "rotation": ROTATION,
                          "fixed": pmeta}, parrays)
    # the most peaks the engine samples (random ones round the sun), for the timing
    many = hand_peaks(design.fixed, design.scene.n_vertices, count=256)[0]
    many.sampled = design.fixed.sampled
    mmeta, marrays = fixed_payload(design, many)
    most = encode_frame({"type": "fixed", "revision": 0, "rotation": ROTATION,
                         "fixed": mmeta}, marrays)
    assert fmeta is not None
    print(f"scene frame {len(scene) / 1e6:.2f} MB, fixed frame {len(fixed) / 1e6:.2f} MB "
          f"({', '.join(f'{k} {v.nbytes / 1e6:.2f}' for k, v in farrays.items())}), "
          f"{fmeta['peaks']['count']} peaks, sampled {fmeta['objects'][0]['sampled']}")
    assert fmeta["objects"][0]["filtered"] is not None and smeta["objects"][0]["filtered"] is None
    return (meta, arrays), (fmeta, farrays), {"/scene.bin": scene, "/fixed.bin": fixed,
                                              "/split.bin": encode_frame(
                                                  {"type": "fixed", "revision": 0,
                                                   "rotation": ROTATION, "fixed": smeta},
                                                  sarrays),
                                              "/plain.bin": plain, "/most.bin": most}


@pytest.fixture(scope="module")
def page(frames) -> Iterator:
    from playwright.sync_api import sync_playwright

    handler = type("Handler", (_Handler,), {"files": frames[2]})
    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(handler, directory=str(DIST)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    site = f"http://127.0.0.1:{server.server_address[1]}"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=ARGS)
        page = browser.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
        page.set_default_timeout(600_000)
        page.goto(f"{site}/harness/prt.html")
        page.wait_for_function("window.prt !== undefined")
        page.evaluate("url => window.prt.load(url)", f"{site}/scene.bin")
        page.errors = errors  # type: ignore[attr-defined]
        page.site = site  # type: ignore[attr-defined]
        yield page
        browser.close()
    server.shutdown()
    server.server_close()


@pytest.mark.parametrize("lights", ["random", "design"])
def test_browser_fixed_layer_equals_model_and_engine(page, design, frames, lights):
    (meta, arrays), fixed, _ = frames
    assert meta["bounce"]
    if lights == "random":
        coeffs = np.random.default_rng(7).uniform(0.0, 0.3, (design.basis.size, 3))
    else:
        coeffs = design.lighting
        q = design.fixed.layer.lobes
        print(f"the design's lights: |L - q| / |q| = "
              f"{np.linalg.norm(coeffs - q) / np.linalg.norm(q):.3f}")
    page.evaluate("([c, r]) => window.prt.setLighting(c, r)", [coeffs.ravel().tolist(), ROTATION])
    assert page.evaluate("url => window.prt.loadFixed(url)", f"{page.site}/fixed.bin")
    ids = np.arange(design.scene.n_vertices)
    for eye in EYES:
        gpu = readback(page, eye)
        model = shade(meta, arrays, coeffs, np.array(eye), fixed=fixed)
        lobes = design.transfer.radiance(coeffs, np.array(eye))
        engine = lobes + design.fixed.radiance(ids, np.array(eye))
        scale = np.percentile(np.abs(engine).max(axis=1), 99)
        if lights == "random":  # (the layer's share does not depend on the lights)
            # not trivial: the peaks' share is large on the sunlit bunny (a view without
            # them is off by more than the gate at many vertices)
            plain = lobes + without_peaks(design.fixed).radiance(ids, np.array(eye))
            print(f"eye {eye}: the engine without its peak sum is off by > 1 % at "
                  f"{(relative_error(plain, engine) > 0.01).mean():.1%} of the lit vertices")
            assert (relative_error(plain, engine) > 0.01).sum() > 100
        for name, ref in (("model", model), ("engine", engine)):
            err = relative_error(gpu, ref)
            print(f"eye {eye} vs {name}: relative error max {err.max():.4%}, 99th "
                  f"{np.percentile(err, 99):.4%}, abs max {np.abs(gpu - ref).max() / scale:.2e}"
                  " of the 99th percentile")
            # measured 0.013-0.044 % with the split-sum; the filtered samples read lightly
            # blurred maps, so SwiftShader's trig precision shows (Vulkan allows sin / cos
            # 2^-11 absolute, atan 4096 ULP; in numpy a 3e-4 rad jitter of the sample
            # directions gives 0.18 % at the 99th percentile): 0.05 % (random lights), 0.14 %
            # (the metal unpainted, the layer alone). Was 1e-3; a v-less coat: 0.84 %
            assert err.max() < 2e-3
            assert np.abs(gpu - ref).max() < 2e-3 * scale
    if lights == "random":  # the gate fails when the view skips the filtered sampling
        assert page.evaluate("url => window.prt.loadFixed(url)", f"{page.site}/split.bin")
        split = readback(page, EYES[0])
        err = relative_error(split, engine_at(design, coeffs, EYES[0]))
        print(f"the split-sum frame against the engine: relative error max {err.max():.2%}")
        assert err.max() > 1e-2
    # another rotation (a drag): the lobe part alone, as the scene frame alone shades it
    page.evaluate("([c, r]) => window.prt.setLighting(c, r)",
                  [coeffs.ravel().tolist(), [0, 0.3, 0]])
    hidden = readback(page, EYES[0])
    plain = design.transfer.radiance(coeffs, np.array(EYES[0]))
    assert relative_error(hidden, plain).max() < 0.01
    assert not page.errors, page.errors


def engine_at(design, coeffs, eye):
    ids = np.arange(design.scene.n_vertices)
    return design.transfer.radiance(coeffs, np.array(eye)) + design.fixed.radiance(
        ids, np.array(eye))


def test_frame_time_with_and_without_the_fixed_layer(page, design):
    """Figures for the report (docs/viewport.md), not a bound: see test_prt_consistency.
    The layer without its peaks (all sampled flags off) is the shader before them."""
    coeffs = np.full(design.basis.size * 3, 0.2).tolist()
    times = {}
    for name, rotation, frame in (("without", [0, 0.3, 0], "fixed"),
                                  ("with, no peaks", ROTATION, "plain"),
                                  ("with peaks, split-sum", ROTATION, "split"),
                                  ("with peaks", ROTATION, "fixed"),
                                  ("with peaks, split-sum again", ROTATION, "split"),
                                  ("with 256 peaks", ROTATION, "most"),
                                  ("without again", [0, 0.3, 0], "fixed")):
        page.evaluate("url => window.prt.loadFixed(url)", f"{page.site}/{frame}.bin")
        page.evaluate("([c, r]) => window.prt.setLighting(c, r)", [coeffs, rotation])
        times[name] = page.evaluate("([e, t]) => window.prt.time(e, t, 3)", [EYES[0], TARGET])
    print("frame time (median ms): "
          + ", ".join(f"{k} {v['median']:.0f}" for k, v in times.items()))
    assert all(np.isfinite(v["median"]) and v["median"] > 0 for v in times.values())
    assert not page.errors, page.errors
