"""Contact blow-ups, before and after the arm's force limit and the floor's rolling friction (docs/sim-models.md,
"Wrist force"; bench/RESULTS.md, "Contact blow-ups"), side by side in one process.

- ``press``: the DexH13 comes down on an object (the yellow ball, the blue can) of a grasp_single scene, pushes
  its wrist target DEPTH below where it met it and closes its fingers, then lifts (what a failed learned grasp
  does). Per case: the object's peak speed beyond falling, peak contact force and deepest penetration (sampled at
  every target update, 100 Hz), and how far it ended from where it stood.
- ``trials``: N scripted trials of a task with perturbed execution (DART, ``--perturb``: the hand drifts off the
  planner's path, so grasps fail as a policy's do). Per trial the objects' peak speed beyond falling (the trial
  record's ``object_speed_max``) and their largest displacement; summed over the failed trials.

Each runs with the limit and rolling floor ("after"), and with both off ("before": the force limit's thresholds
set to infinity, the floor back to condim 3 without rolling friction). One JSON line per case.

Run: ``uv run python bench/diag_contact.py press`` or ``... trials --task grasp_single --trials 20 --perturb 2``
(MUJOCO_GL=egl unless set; one core: ``taskset -c 1``).
"""

from __future__ import annotations

import argparse
import json
import os

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from advdex_eval.env import TaskEnv  # noqa: E402
from advdex_eval.runner.execute import run_trial  # noqa: E402
from advdex_eval.runner.perturb import Perturbation  # noqa: E402
from advdex_eval.runner.plan import Trial  # noqa: E402
from advdex_eval.runner.registry import PolicyContext, build_policy, resolve_policy  # noqa: E402
from advdex_eval.tasks import protocol  # noqa: E402
from advdex_eval.tasks.scene import home_native  # noqa: E402


def set_physics(env: TaskEnv, fixed: bool) -> None:
    """``fixed`` False: the force limit never engages and the floor rolls freely, as before the fix."""
    limit = env.hand.wrist_force
    if not fixed:
        limit.force = limit.torque = limit.free_force = np.inf
    floor = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    if not fixed:
        env.model.geom_condim[floor], env.model.geom_friction[floor][2] = 3, 0.0


class ContactWatch:
    """TaskEnv's object_speed sampler, also keeping the object's peak contact force and deepest penetration."""

    def __init__(self, speed, body: int):
        self.speed, self.body, self.force, self.depth = speed, body, 0.0, 0.0
        self.wrench = np.zeros(6)

    def __call__(self, data) -> None:
        self.speed(data)
        model = self.model
        for i in range(data.ncon):
            if self.body in model.geom_bodyid[data.contact.geom[i]]:
                mujoco.mj_contactForce(model, data, i, self.wrench)
                self.force = max(self.force, float(self.wrench[0]))
                self.depth = max(self.depth, -float(data.contact.dist[i]))


def touches(env: TaskEnv, body: int) -> bool:
    m, d, hand = env.model, env.data, env.model.body_rootid[env.hand.root]
    return any(
        body in m.geom_bodyid[d.contact.geom[i]] and hand in m.body_rootid[m.geom_bodyid[d.contact.geom[i]]]
        for i in range(d.ncon)
    )


def press(name: str, depth: float, fixed: bool) -> dict:
    env = TaskEnv("grasp_single", embodiment="dexh13", render=False)
    spec = next(s for s in protocol("grasp_single", 0) if env.reset(s) and env.info["target"] == name)
    env.reset(spec)
    set_physics(env, fixed)
    body = mujoco.mj_name2id(env.model, mujoco.mjtObj.mjOBJ_BODY, name)
    watch = ContactWatch(env.object_speed, body)
    watch.model, env.object_speed = env.model, watch
    start = env.data.xpos[body].copy()
    native = home_native("dexh13")

    def go(target, steps, fingers=None):
        for k in range(steps):
            native[:3] = native[:3] + (target - native[:3]) / (steps - k)
            if fingers is not None:
                native[6:] = native[6:] + (fingers - native[6:]) / (steps - k)
            env.step(native)

    go(np.array([start[0] - 0.02, start[1], native[2]]), 15)
    while not touches(env, body) and native[2] > 0:
        native[2] -= 0.005
        env.step(native)
    bottom = native[:3] - [0.0, 0.0, depth]
    go(bottom, 15)
    go(bottom, 15, env.model.actuator_ctrlrange[env.hand.ctrl, 1])
    go(bottom + [0.0, 0.0, depth + 0.15], 25)
    go(native[:3].copy(), 10)
    return {
        "case": "press",
        "physics": "after" if fixed else "before",
        "object": name,
        "depth_m": depth,
        "speed_beyond_falling_m_s": round(watch.speed.top, 2),
        "peak_contact_force_N": round(watch.force, 1),
        "deepest_penetration_mm": round(1000 * watch.depth, 1),
        "displacement_m": round(float(np.linalg.norm(env.data.xpos[body][:2] - start[:2])), 2),
    }


def trials(task: str, n: int, perturb: float, seed: int, fixed: bool) -> dict:
    env = TaskEnv(task, embodiment="dexh13", render=False)
    policy = build_policy(resolve_policy("scripted"), PolicyContext("dexh13", (task,), 10.0, seed))
    rows = []
    for k, spec in enumerate(protocol(task, seed)[:n]):
        start = {}

        def watch(e, start=start):
            if not start:  # after the reset (a new scene compiles a new model)
                set_physics(e, fixed)
                start.update({b: e.data.xpos[b][:2].copy() for b in e.object_speed.bodies})

        record = run_trial(env, policy, Trial(k, k, spec), replan=8, watch=watch, perturb=Perturbation(perturb))
        moved = max(float(np.linalg.norm(env.data.xpos[b][:2] - xy)) for b, xy in start.items())
        rows.append((record["success"], record["object_speed_max"], moved))
    failed = [r for r in rows if not r[0]]
    return {
        "case": "trials",
        "physics": "after" if fixed else "before",
        "task": task,
        "perturb": perturb,
        "seed": seed,
        "successes": sum(r[0] for r in rows),
        "trials": len(rows),
        "failed_max_speed_beyond_falling_m_s": round(max((r[1] for r in failed), default=0.0), 2),
        "failed_max_displacement_m": round(max((r[2] for r in failed), default=0.0), 2),
        "failed_over_2_5_m_s": sum(r[1] > 2.5 for r in failed),
        "failed_over_1_m": sum(r[2] > 1.0 for r in failed),
        "all_max_speed_beyond_falling_m_s": round(max(r[1] for r in rows), 2),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("case", choices=("press", "trials"))
    parser.add_argument("--task", default="grasp_single")
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--perturb", type=float, default=2.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for fixed in (False, True):
        if args.case == "press":
            for name in ("yellow_ball", "blue_can"):
                for depth in (0.03, 0.06):
                    print(json.dumps(press(name, depth, fixed)), flush=True)
        else:
            print(json.dumps(trials(args.task, args.trials, args.perturb, args.seed, fixed)), flush=True)


if __name__ == "__main__":
    main()
