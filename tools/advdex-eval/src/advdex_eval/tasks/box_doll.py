"""box_doll: put the doll (a compound body: torso, head, arms, legs) into the toy box (the paper's Table 3,
"Box Doll"; human-only in training)."""

from __future__ import annotations

from advdex_eval.tasks.objects import DOLL, TOY_BOX, TOY_BOX_HEIGHT, TOY_BOX_INNER
from advdex_eval.tasks.state import in_receptacle, receptacle
from advdex_eval.tasks.task import Task


class BoxDoll(Task):
    name = "box_doll"
    time_limit_s = 20.0
    instruction_template = "put the {object} into the box"

    def populate(self, scene, variant, rng):
        scene.add(DOLL)
        scene.add(TOY_BOX)

    def place(self, model, data, rng, layout, region, meta):
        """The box near the centre of the diagonally opposite region, the doll lying on its back in ``region``."""
        box = self.fix(model, data, layout, TOY_BOX.key, TOY_BOX, 3 - region)
        self.put(model, data, rng, layout, DOLL.key, DOLL, region)
        return {
            "target": DOLL.key,
            "target_object": DOLL.key,
            "object": DOLL.label,
            "receptacle": receptacle(TOY_BOX, box, TOY_BOX_INNER, TOY_BOX_HEIGHT),
        }

    def success(self, model, data, info):
        return in_receptacle(model, data, info["target"], info["object"], info["receptacle"])
