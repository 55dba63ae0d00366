"""Offscreen renderers, made in one place.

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


def offscreen_renderer(model: mujoco.MjModel, size: int, shadows: bool = False) -> mujoco.Renderer:
    """A ``size`` x ``size`` renderer of ``model``, shadows as asked and reflections off (software rendering is
    several times slower with them); the model's offscreen buffer is enlarged to fit.

    Made for each new model (a trial's scene), so made cheaply: the smallest font (no text is drawn; MuJoCo's
    default 150% font took 110 ms of the 175 ms a renderer cost) and room in the scene for every geom and site
    of the model plus SPARE_GEOMS decorations instead of 10000 (30-90 ms to allocate)."""
    _import_triton_first()
    buffer = model.vis.global_
    buffer.offwidth, buffer.offheight = max(buffer.offwidth, size), max(buffer.offheight, size)
    room = model.ngeom + model.nsite + SPARE_GEOMS
    renderer = mujoco.Renderer(model, size, size, max_geom=room, font_scale=mujoco.mjtFontScale.mjFONTSCALE_50)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = bool(shadows)
    renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
    return renderer


@functools.cache
def rendering_error() -> str | None:
    """Why offscreen rendering does not work in this process (no EGL or other GL context), or None."""
    try:
        offscreen_renderer(mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>"), 8).close()
    except Exception as err:
        return f"offscreen rendering unavailable (MUJOCO_GL={os.environ.get('MUJOCO_GL')}): {err}"
    return None
