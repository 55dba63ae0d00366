"""tool_use: a metal bar lies in the middle of a slot, a covered channel 1.4 cm wide and high and 14 cm long,
narrower than any finger of the three hands; push it out with the stick's 1 cm shaft (the paper's Table 3, "Tool
Use"; human-only in training). Success: the bar entirely outside the slot, at either end."""

from __future__ import annotations

import numpy as np

from advdex_eval.tasks.geometry import yaw_quat
from advdex_eval.tasks.objects import BAR, BAR_HALF, STICK, TUNNEL, TUNNEL_HALF_LENGTH
from advdex_eval.tasks.regions import WORKSPACE, region_bounds
from advdex_eval.tasks.state import body_id, set_pose
from advdex_eval.tasks.task import Task

STICK_YAW = np.radians(20)  # the stick lies along y within this, its shaft toward the middle (y = 0)


class ToolUse(Task):
    name = "tool_use"
    time_limit_s = 30.0
    instruction_template = "use the {tool} to push the {object} out of the slot"

    def populate(self, scene, variant, rng):
        for thing in (STICK, TUNNEL, BAR):
            scene.add(thing)

    def place(self, model, data, rng, layout, region, meta):
        """The slot along y across the other depth (x) band, its centre near y = 0; the bar in its middle; the
        stick in ``region``, lying along y within 20 degrees, its shaft pointing to the middle of the table."""
        lo, hi = WORKSPACE
        band = lo[0] + (hi[0] - lo[0]) * (0.75 - 0.5 * (region // 2))
        slot = layout.sample(np.array([band - 0.01, -0.02]), np.array([band + 0.01, 0.02]), TUNNEL.half_xy)
        set_pose(model, data, TUNNEL.key, [*slot, 0.0])
        bar = [slot[0], slot[1] + rng.uniform(-0.02, 0.02), BAR.rest_z]
        set_pose(model, data, BAR.key, bar)
        yaw = rng.uniform(-STICK_YAW, STICK_YAW) + np.pi * (region % 2)  # the shaft (+y) from the left side: -y
        half = np.abs([[np.cos(yaw), np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]) @ STICK.half_xy
        stick = layout.sample(*region_bounds(region), half)
        set_pose(model, data, STICK.key, [*stick, STICK.rest_z], yaw_quat(yaw))
        return {
            "target": STICK.key,
            "target_object": STICK.key,
            "tool": STICK.label,
            "object": BAR.label,
            "goal_object": BAR.key,
            "slot": {"body": TUNNEL.key, "pos": [*map(float, slot), 0.0], "half_length": TUNNEL_HALF_LENGTH},
        }

    def success(self, model, data, info):
        slot = info["slot"]
        along = abs(data.xpos[body_id(model, info["goal_object"])][1] - slot["pos"][1])
        inside = slot["half_length"] + BAR_HALF[1] - along
        if inside > 0:
            return False, f"the {info['object']} is {100 * inside:.1f} cm short of leaving the slot"
        return True, None
