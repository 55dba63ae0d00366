"""Cost of one 10 Hz control step of the DexH13 scene: 50 physics steps (500 Hz) + one 96x96 render, target
<= 10 ms median; and what shadows, reflections and multisampling cost in software (Mesa EGL) rendering.

Run: ``uv run python bench/bench_sim_step.py`` (sets MUJOCO_GL=egl unless set). The scene: the right DexH13 hand
(advdex_eval.sim) closing its fingers over a box on a reflective, checkered table, one shadow-casting light, one
fixed camera. The render settings (MuJoCo's defaults: 4x multisampling, 4096 shadow map, round geoms in 28
slices, shadows and reflections on; and the task scenes', ``sim.render.QUALITY``) run round-robin, each on its
own MjData, so that a load change on a shared machine hits all of them alike; the task scenes' settings
through the tasks' renderer (advdex_eval.sim.render.OffscreenRenderer), the others through mujoco.Renderer.
Prints one JSON line per setting: medians (ms, wall clock) of the physics (50 mj_step), the render
(update_scene + render) and the whole control step, the step's process CPU time (all threads, Mesa's included:
less sensitive to other jobs on the machine), and the load average; if rendering is unavailable, one line
saying why and the physics alone. Mesa's llvmpipe threads follow LP_NUM_THREADS (0 = render in the caller, what
the project sets unless it is set).
"""

from __future__ import annotations

import json
import os
import statistics
import time

os.environ.setdefault("MUJOCO_GL", "egl")
GL = os.environ["MUJOCO_GL"]
try:
    import mujoco
except Exception as err:  # the GL backend does not load: import without it, measure the physics alone
    GL = f"{GL} failed to load: {err}"
    os.environ["MUJOCO_GL"] = "disable"
    import mujoco

import numpy as np  # noqa: E402

from advdex_eval.sim import HandModel, hand_options, hand_spec  # noqa: E402
from advdex_eval.sim.render import QUALITY, OffscreenRenderer  # noqa: E402

CONTROL_STEPS, WARMUP = 60, 5
PHYSICS_STEPS = 50  # 0.1 s at 500 Hz
SIZE = 96
TARGET_MS = 10.0
# (offscreen multisamples, shadow map size, slices and stacks of round geoms, shadows, reflections): MuJoCo's
# defaults (4, 4096, 28, 16), without multisampling and with the smaller map, and the task scenes' (sim.render.QUALITY)
PROJECT = tuple(QUALITY[name] for name in ("offsamples", "shadowsize", "numslices", "numstacks"))
SETTINGS = [(4, 4096, 28, 16, False, False), (4, 4096, 28, 16, True, False), (4, 4096, 28, 16, False, True)]
SETTINGS += [(4, 4096, 28, 16, True, True), (0, 1024, 28, 16, False, False), (0, 1024, 28, 16, True, False)]
SETTINGS += [(0, 1024, 28, 16, False, True), (*PROJECT, False, False), (*PROJECT, True, False)]
SCENE = """
<mujoco model="bench_dexh13">
  <visual><global offwidth="96" offheight="96"/></visual>
  <asset>
    <texture name="checker" type="2d" builtin="checker" rgb1=".45 .40 .35" rgb2=".38 .33 .29" width="128" height="128"/>
    <material name="table" texture="checker" texrepeat="8 8" reflectance="0.2"/>
    <material name="object" rgba=".8 .3 .2 1"/>
  </asset>
  <worldbody>
    <light name="key" pos="0.3 -0.3 1.2" dir="-0.25 0.25 -1" castshadow="true"/>
    <geom name="table" type="plane" size="0.6 0.6 0.01" material="table"/>
    <body name="object" pos="0.05 0 0.03">
      <freejoint/>
      <geom type="box" size="0.03 0.03 0.03" material="object" mass="0.1"/>
    </body>
    <camera name="front" pos="0.45 0 0.35" xyaxes="0 1 0 -0.61 0 0.79"/>
  </worldbody>
</mujoco>
"""


def build() -> tuple[mujoco.MjModel, HandModel]:
    scene = mujoco.MjSpec.from_string(SCENE)
    hand_options(scene)  # the task scenes' physics
    scene.attach(hand_spec("dexh13"), prefix="right/", frame=scene.worldbody.add_frame())
    model = scene.compile()
    return model, HandModel(model, "dexh13", "right", "right/")


def pose(hand: HandModel, k: int) -> np.ndarray:
    """Palm down over the box, fingers closing and opening over 4 s."""
    closure = 0.5 * (1 - np.cos(2 * np.pi * k / 40))
    joints = hand.embodiment.lower + closure * (hand.embodiment.upper - hand.embodiment.lower) * 0.8
    return np.concatenate([[-0.07, 0.0, 0.1 - 0.02 * closure], [np.pi, 0.0, 0.0], joints])


def renderers(model: mujoco.MjModel) -> dict[tuple[int, int, int, int], mujoco.Renderer | OffscreenRenderer]:
    """One renderer per (multisamples, shadow map size, slices, stacks): all are fixed when the renderer's
    MjrContext is made. The task scenes' settings are drawn by their own renderer (OffscreenRenderer), the
    others by mujoco.Renderer. The project's is made first: its GL context sets up Mesa for the process (its
    LP_NUM_THREADS, sim.render._shared_gl_context), so every row renders as the task scenes do."""
    made = {}
    for key in sorted({setting[:4] for setting in SETTINGS}, key=lambda key: key != PROJECT):
        quality = model.vis.quality
        quality.offsamples, quality.shadowsize, quality.numslices, quality.numstacks = key
        made[key] = OffscreenRenderer(model, SIZE) if key == PROJECT else mujoco.Renderer(model, SIZE, SIZE)
    return made


def main() -> None:
    model, hand = build()
    try:
        made = renderers(model)
    except Exception as err:  # no GL context: report the physics alone
        made = {}
        print(json.dumps({"bench": "sim_step", "render": "unavailable", "gl": GL, "reason": str(err)}), flush=True)
    settings = SETTINGS if made else [(None, None, None, None, False, False)]
    datas = [mujoco.MjData(model) for _ in settings]
    for data in datas:
        hand.set_native(data, pose(hand, 0))
    times = {setting: {"physics": [], "render": [], "step": [], "cpu_step": []} for setting in settings}
    for k in range(WARMUP + CONTROL_STEPS):
        for setting, data in zip(settings, datas, strict=True):
            *key, shadows, reflections = setting
            start, cpu_start = time.perf_counter(), time.process_time()
            hand.drive(model, data, pose(hand, k), PHYSICS_STEPS)  # TaskEnv.step's physics: targets ramped
            physics = time.perf_counter()
            if made:
                renderer = made[tuple(key)]
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = shadows
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = reflections
                renderer.update_scene(data, camera="front")
                renderer.render()
            end, cpu_end = time.perf_counter(), time.process_time()
            if k >= WARMUP:
                spans = {"physics": physics - start, "render": end - physics, "step": end - start}
                for key, value in (spans | {"cpu_step": cpu_end - cpu_start}).items():
                    times[setting][key].append(1000 * value)
    for (samples, shadow_size, slices, stacks, shadows, reflections), measured in times.items():
        medians = {f"{key}_ms": round(statistics.median(v), 3) for key, v in measured.items()}
        record = {"bench": "sim_step", "scene": "dexh13 + table + box, 96x96", "gl": GL}
        record |= {"rendered": bool(made), "offsamples": samples, "shadowsize": shadow_size}
        record |= {"numslices": slices, "numstacks": stacks}
        record |= {"shadows": shadows, "reflections": reflections, **medians}
        record |= {"target_ms": TARGET_MS, "meets_target": medians["step_ms"] <= TARGET_MS if made else None}
        record |= {"control_steps": CONTROL_STEPS, "cpus": os.cpu_count(), "load_avg_1min": os.getloadavg()[0]}
        record |= {"lp_num_threads": os.environ.get("LP_NUM_THREADS")}
        print(json.dumps(record), flush=True)


if __name__ == "__main__":
    main()
