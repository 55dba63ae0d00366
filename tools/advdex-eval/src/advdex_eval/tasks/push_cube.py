"""push_cube: push a cube until its centre is within 3 cm of the target, without lifting it (the paper's Table 2,
"Push Cube"). Lifted: its lowest corner more than 1 cm above the table at any control step; tipping onto an
edge while pushing is not lifting."""

from __future__ import annotations

import numpy as np

from advdex_eval.tasks.objects import CUBE, TARGET, TARGET_RADIUS
from advdex_eval.tasks.state import body_id, set_pose
from advdex_eval.tasks.task import Task

REACH, LIFT = 0.03, 0.01  # m
MIN_PUSH = 0.1  # the target is at least this far from the cube's start


def clearance(model, data, name: str, half: float) -> float:
    """Height of a cube's lowest corner above the table (cube of half size ``half``)."""
    index = body_id(model, name)
    return float(data.xpos[index][2] - half * np.abs(data.xmat[index][6:9]).sum())


class PushCube(Task):
    name = "push_cube"
    time_limit_s = 20.0
    instruction_template = "push the {object} onto the {goal_label}"

    def populate(self, scene, variant, rng):
        scene.add(CUBE)
        scene.add(TARGET, "goal")

    def place(self, model, data, rng, layout, region, meta):
        """The cube in ``region``, the target in the other depth of the same side (region ^ 2), >= MIN_PUSH away."""
        cube = np.array(self.put(model, data, rng, layout, CUBE.key, CUBE, region))
        goal = layout.in_region(region ^ 2, TARGET_RADIUS, away=(cube[:2], MIN_PUSH))
        set_pose(model, data, "goal", [*goal, 0.0])
        return {
            "target": CUBE.key,
            "target_object": CUBE.key,
            "object": CUBE.label,
            "goal_label": TARGET.label,
            "goal": {"body": "goal", "pos": [*map(float, goal), 0.0], "radius": REACH},
        }

    def update(self, model, data, info):
        lift = clearance(model, data, info["target"], CUBE.rest_z)
        info["monitor"]["max_lift"] = max(info["monitor"].get("max_lift", 0.0), lift)

    def success(self, model, data, info):
        lift = max(info["monitor"].get("max_lift", 0.0), clearance(model, data, info["target"], CUBE.rest_z))
        if lift > LIFT:
            return False, f"the cube was lifted {100 * lift:.1f} cm off the table"
        offset = data.xpos[body_id(model, info["target"])][:2] - np.asarray(info["goal"]["pos"][:2])
        distance = float(np.linalg.norm(offset))
        if distance > REACH:
            return False, f"the cube's centre is {100 * distance:.1f} cm from the target (needs {100 * REACH:.0f})"
        return True, None
