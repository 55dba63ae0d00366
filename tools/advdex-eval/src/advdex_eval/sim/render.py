"""Offscreen renderers, made in one place: OffscreenRenderer, on one GL context shared by the process's
renderers (use them from one thread at a time).

Mesa's software renderer (llvmpipe, what MUJOCO_GL=egl uses on a machine without a GPU) and triton (which torch
imports lazily, e.g. when transformers loads the policy's text encoder) each carry their own LLVM: importing
triton in a process where llvmpipe has already run kills it with a segmentation fault (MuJoCo 4.0.1, Mesa EGL,
triton 3.9), while the other order works. So triton, when it is installed, is imported before the first renderer
is made (0.2 s, once per process).
"""

from __future__ import annotations

import contextlib
import functools
import os

import mujoco
import numpy as np

# The task scenes' offscreen quality: no multisampling, a 1024 shadow map, and round geoms (capsules, cylinders,
# spheres) drawn with 16 slices and 8 stacks instead of MuJoCo's 28 and 16. In software, a 96x96 frame of the
# DexH13's grasp_single scene took 6-8 ms with 28 x 16 and 3-4.4 ms with 16 x 8; the facets' departure from a
# 1 cm capsule (0.2 mm) is a thirtieth of a pixel at 96 px (docs/sim-models.md, "Speed").
QUALITY = {"offsamples": 0, "shadowsize": 1024, "numslices": 16, "numstacks": 8}
SPARE_GEOMS = 1000  # a renderer's room for decorations beyond the model's own geoms and sites


def set_quality(quality) -> None:
    """Give a spec's ``visual.quality`` (or a model's ``vis.quality``, before its renderers are made) QUALITY."""
    for name, value in QUALITY.items():
        setattr(quality, name, value)


@functools.cache
def _import_triton_first() -> None:
    with contextlib.suppress(ImportError):
        import triton  # noqa: F401


@functools.cache
def _shared_gl_context():
    """The process's GL context, made current: every renderer draws on it (each has its own MjrContext and
    framebuffer). A fresh context made a renderer cost 150-200 ms in llvmpipe and its first frame 30 ms; on the
    shared one, 10-20 ms and 4 ms, and every trial's new scene needs a new renderer.

    Mesa's llvmpipe rasterises in the calling thread (LP_NUM_THREADS=0, read when the process's first context is
    made) unless LP_NUM_THREADS is set: handing a frame to its threads cost more than it saved, 96 px frames took
    3.3-4.5 ms of wall and CPU time with them and 2.7-2.8 ms without, and workers fill every core anyway (480 px:
    15 ms of CPU time without against 18 with, though 15 ms of wall time against 11). The images are the same."""
    from mujoco import gl_context

    if gl_context.GLContext is None:
        raise RuntimeError(f"MuJoCo has no GL backend (MUJOCO_GL={os.environ.get('MUJOCO_GL')})")
    os.environ.setdefault("LP_NUM_THREADS", "0")
    _import_triton_first()
    context = gl_context.GLContext(64, 64)  # a window's size: MuJoCo draws into its own offscreen framebuffers
    context.make_current()
    return context


class OffscreenRenderer:
    """``size`` x ``size`` RGB images (uint8, top row first) of a camera of ``model``: shadows as asked,
    reflections off (software rendering is several times slower with them); the model's offscreen buffer is
    enlarged to fit. The same images as ``mujoco.Renderer`` with those flags, made for less (see
    _shared_gl_context): the smallest font (no text is drawn) and room in the scene for the model's geoms and
    sites plus SPARE_GEOMS decorations, not 10000 (30-90 ms to allocate)."""

    def __init__(self, model: mujoco.MjModel, size: int, shadows: bool = False):
        buffer = model.vis.global_
        buffer.offwidth, buffer.offheight = max(buffer.offwidth, size), max(buffer.offheight, size)
        self.gl = _shared_gl_context()
        self.gl.make_current()
        self.model, self.size = model, int(size)
        self.scene = mujoco.MjvScene(model, maxgeom=model.ngeom + model.nsite + SPARE_GEOMS)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self.option, self.camera = mujoco.MjvOption(), mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self.rect = mujoco.MjrRect(0, 0, self.size, self.size)
        self.context: mujoco.MjrContext | None = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_50)

    def update_scene(self, data: mujoco.MjData, camera: str) -> None:
        """Take the scene to draw from ``data``, seen from the model's camera named ``camera``."""
        index = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
        if index < 0:
            raise ValueError(f"the model has no camera {camera!r}")
        self.camera.fixedcamid = index
        mujoco.mjv_updateScene(
            self.model, data, self.option, None, self.camera, mujoco.mjtCatBit.mjCAT_ALL.value, self.scene
        )

    def render(self) -> np.ndarray:
        """(size, size, 3) uint8: the scene last updated, drawn into this renderer's own framebuffer."""
        if self.context is None:
            raise RuntimeError("render cannot be called after close")
        self.gl.make_current()
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self.context)
        mujoco.mjr_render(self.rect, self.scene, self.context)
        image = np.empty((self.size, self.size, 3), np.uint8)
        mujoco.mjr_readPixels(image, None, self.rect, self.context)
        return np.flipud(image).copy()  # OpenGL's rows start at the bottom

    def close(self) -> None:
        if self.context is not None:
            self.gl.make_current()
            self.context.free()
            self.context = None


@functools.cache
def rendering_error() -> str | None:
    """Why offscreen rendering does not work in this process (no EGL or other GL context), or None."""
    try:
        OffscreenRenderer(mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>"), 8).close()
    except Exception as err:
        return f"offscreen rendering unavailable (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {err}"
    return None
