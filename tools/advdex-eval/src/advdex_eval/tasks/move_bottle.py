"""move_bottle: move the bottle, upright, into the target area (the paper's Table 3, "Move Bottle"; human-only in
training). Success: standing on the table (tilt under 15 degrees) with its base centre inside the area, let go of."""

from __future__ import annotations

import numpy as np

from advdex_eval.tasks.objects import AREA, AREA_HALF, BOTTLE
from advdex_eval.tasks.state import body_id, held, set_pose, upright
from advdex_eval.tasks.task import Task

MIN_MOVE = 0.12  # the area's centre is at least this far from the bottle's start


class MoveBottle(Task):
    name = "move_bottle"
    time_limit_s = 20.0
    instruction_template = "move the {object} upright into the {area_label}"

    def populate(self, scene, variant, rng):
        scene.add(BOTTLE)
        scene.add(AREA)

    def place(self, model, data, rng, layout, region, meta):
        """The bottle standing in ``region``, the area on the other side (region ^ 1)."""
        bottle = np.array(self.put(model, data, rng, layout, BOTTLE.key, BOTTLE, region))
        area = [*map(float, layout.in_region(region ^ 1, AREA.radius, away=(bottle[:2], MIN_MOVE))), 0.0]
        set_pose(model, data, AREA.key, area)
        return {
            "target": BOTTLE.key,
            "target_object": BOTTLE.key,
            "object": BOTTLE.label,
            "area_label": AREA.label,
            "area": {"body": AREA.key, "pos": area, "half": AREA_HALF},
        }

    def success(self, model, data, info):
        label = info["object"]
        ok, why = upright(model, data, info["target"], label)
        if not ok:
            return ok, why
        base = data.xpos[body_id(model, info["target"])]
        outside = float(np.max(np.abs(base[:2] - info["area"]["pos"][:2])) - info["area"]["half"])
        if outside > 0:
            return False, f"the {label} is {100 * outside:.1f} cm outside the area"
        if base[2] > 0.01:
            return False, f"the {label} is above the area, not standing in it"
        if held(model, data, info["target"]):
            return False, f"the {label} is in the area but still held"
        return True, None
