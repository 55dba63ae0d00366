"""stack_bottle: place the bottle upright on the rack, tilted under 15 degrees, resting there (let go of, nearly
still, on the rack's platform) for at least 1 s (the paper's Table 2, "Stack Bottle")."""

from __future__ import annotations

import numpy as np

from advdex_eval.tasks.objects import BOTTLE, RACK, RACK_INNER, RACK_TOP
from advdex_eval.tasks.state import body_id, held, pose, speed, touching, upright
from advdex_eval.tasks.task import Task

REST_S, STILL = 1.0, 0.05  # s, m/s


class StackBottle(Task):
    name = "stack_bottle"
    time_limit_s = 25.0
    instruction_template = "place the {object} upright on the rack"

    def populate(self, scene, variant, rng):
        scene.add(BOTTLE)
        scene.add(RACK)

    def place(self, model, data, rng, layout, region, meta):
        """The rack near the centre of the diagonally opposite region, the bottle standing in ``region``."""
        rack = self.fix(model, data, layout, RACK.key, RACK, 3 - region)
        self.put(model, data, rng, layout, BOTTLE.key, BOTTLE, region)
        return {
            "target": BOTTLE.key,
            "target_object": BOTTLE.key,
            "object": BOTTLE.label,
            "rack": {"body": RACK.key, "pos": rack, "top": RACK_TOP, "inner": RACK_INNER},
        }

    def resting(self, model, data, info) -> tuple[bool, str | None]:
        """Whether the bottle stands upright on the rack, let go of and nearly still, now."""
        ok, why = upright(model, data, info["target"], info["object"])
        if not ok:
            return ok, why
        rack = pose(model, data, info["rack"]["body"])
        base = data.xpos[body_id(model, info["target"])] - rack[:3]
        on = np.all(np.abs(base[:2]) < info["rack"]["inner"]) and abs(base[2] - info["rack"]["top"]) < 0.01
        rack_bodies = np.arange(model.nbody) == body_id(model, info["rack"]["body"])
        if not (on and touching(model, data, info["target"], rack_bodies)):
            return False, f"the {info['object']} is not standing on the rack"
        if held(model, data, info["target"]):
            return False, f"the {info['object']} is on the rack but still held"
        if speed(model, data, info["target"]) > STILL:
            return False, f"the {info['object']} is still moving"
        return True, None

    def update(self, model, data, info):
        ok, _ = self.resting(model, data, info)
        since = info["monitor"].get("rest_since")
        info["monitor"]["rest_since"] = (data.time if since is None else since) if ok else None

    def success(self, model, data, info):
        ok, why = self.resting(model, data, info)
        if not ok:
            return ok, why
        since = info["monitor"].get("rest_since")
        rested = 0.0 if since is None else data.time - since
        if rested < REST_S - 1e-6:
            return False, f"the {info['object']} has rested on the rack {rested:.1f} s of {REST_S:.0f} s"
        return True, None
