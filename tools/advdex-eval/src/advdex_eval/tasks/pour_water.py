"""pour_water: tilt a cup holding N_BALLS small balls ("water") so that at least half of them end in the bowl
(the paper's Table 2, "Pour Water"). The balls are frictionless (condim 1) 2 g spheres on three slide joints each
(a frictionless sphere's rotation never matters: half the degrees of freedom of a free joint)."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from advdex_eval.tasks.objects import BALL, BALL_RADIUS, BOWL, BOWL_HEIGHT, BOWL_INNER, CUP, CUP_INNER, N_BALLS
from advdex_eval.tasks.state import body_id
from advdex_eval.tasks.task import Task

BALLS = tuple(f"ball_{k:02d}" for k in range(N_BALLS))
PER_LAYER = 8  # one in the middle, 7 on a ring


def ball_offsets(n: int = N_BALLS) -> np.ndarray:
    """(n, 3) ball centres in the cup's frame: layers of PER_LAYER, 1 mm apart, each ring turned half a step."""
    ring = CUP_INNER - BALL_RADIUS - 0.003
    offsets = []
    for k in range(n):
        layer, slot = divmod(k, PER_LAYER)
        z = 0.004 + BALL_RADIUS + 0.0005 + layer * (2 * BALL_RADIUS + 0.001)
        angle = 2 * np.pi * (slot + layer / 2) / (PER_LAYER - 1)
        radius = 0.0 if slot == 0 else ring
        offsets.append([radius * np.cos(angle), radius * np.sin(angle), z])
    return np.array(offsets)


class PourWater(Task):
    name = "pour_water"
    time_limit_s = 25.0
    instruction_template = "pour the water from the cup into the bowl"
    needed = math.ceil(N_BALLS / 2)

    def populate(self, scene, variant, rng):
        scene.add(CUP)
        scene.add(BOWL)
        for name in BALLS:
            ball = scene.add(BALL, name, free=False)
            for axis, direction in zip("xyz", np.eye(3), strict=True):
                ball.add_joint(name=f"{name}/{axis}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=direction)

    def place(self, model, data, rng, layout, region, meta):
        """The bowl near the centre of the diagonally opposite region, the cup upright in ``region``, the balls
        in it (their slide joints' positions are their world positions)."""
        bowl = self.fix(model, data, layout, BOWL.key, BOWL, 3 - region)
        cup = np.array(self.put(model, data, rng, layout, CUP.key, CUP, region))
        for name, offset in zip(BALLS, ball_offsets(), strict=True):
            data.qpos[model.jnt_qposadr[model.body_jntadr[body_id(model, name)]] + np.arange(3)] = cup + offset
        return {
            "target": CUP.key,
            "target_object": CUP.key,
            "balls": list(BALLS),
            "needed": self.needed,
            "bowl": {"body": BOWL.key, "pos": bowl, "inner_radius": BOWL_INNER, "height": BOWL_HEIGHT},
        }

    def balls_in_bowl(self, model, data, info) -> int:
        bowl = data.xpos[body_id(model, info["bowl"]["body"])]
        balls = data.xpos[[body_id(model, name) for name in info["balls"]]] - bowl
        inside = (np.linalg.norm(balls[:, :2], axis=1) < info["bowl"]["inner_radius"]) & (balls[:, 2] > 0)
        return int(np.count_nonzero(inside & (balls[:, 2] < info["bowl"]["height"])))

    def success(self, model, data, info):
        n = self.balls_in_bowl(model, data, info)
        if n < info["needed"]:
            return False, f"{n} of {len(info['balls'])} balls in the bowl (needs {info['needed']})"
        return True, None
