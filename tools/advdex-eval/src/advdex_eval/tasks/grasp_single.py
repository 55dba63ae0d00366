"""grasp_single: pick the named object and place it into the box (the paper's Table 2, "Grasp Single Object", and
its "Unseen Objects" / "Unseen Environment" columns as variants)."""

from __future__ import annotations

from advdex_eval.tasks.objects import BOX, BOX_HEIGHT, BOX_INNER, CATALOGUE, GRASP_SETS
from advdex_eval.tasks.scene import VARIANTS
from advdex_eval.tasks.state import in_receptacle, receptacle
from advdex_eval.tasks.task import Task


class GraspSingle(Task):
    name = "grasp_single"
    time_limit_s = 20.0
    instruction_template = "pick up the {object} and place it into the box"
    variants = VARIANTS

    def populate(self, scene, variant, rng):
        objects = GRASP_SETS.get(variant, GRASP_SETS["default"])
        target, other = (objects[k] for k in rng.choice(len(objects), 2, replace=False))
        scene.meta |= {"target": target.key, "other": other.key}
        for thing in (target, other, BOX):
            scene.add(thing)

    def place(self, model, data, rng, layout, region, meta):
        """The box near the centre of the diagonally opposite region, the target in ``region``, the other
        object beside it (region ^ 1)."""
        box = self.fix(model, data, layout, BOX.key, BOX, 3 - region)
        target = CATALOGUE[meta["target"]]
        self.put(model, data, rng, layout, target.key, target, region)
        self.put(model, data, rng, layout, meta["other"], CATALOGUE[meta["other"]], region ^ 1)
        return {
            "target": target.key,
            "target_object": target.key,
            "object": target.label,
            "others": [meta["other"]],
        } | {"receptacle": receptacle(BOX, box, BOX_INNER, BOX_HEIGHT)}

    def success(self, model, data, info):
        return in_receptacle(model, data, info["target"], info["object"], info["receptacle"])
