"""grasp_multi: move two or three objects into a basket one after another (the paper's Table 2, "Multi-Object
Grasp"). Success: all of them inside and let go of; the order is not checked."""

from __future__ import annotations

from advdex_eval.tasks.objects import BASKET, BASKET_HEIGHT, BASKET_INNER, CATALOGUE, GRASP_SETS
from advdex_eval.tasks.scene import VARIANTS
from advdex_eval.tasks.state import in_receptacle, receptacle
from advdex_eval.tasks.task import Task


def _enumerate(labels: list[str]) -> str:
    """ "a", "a and the b", "a, the b and the c"."""
    *head, last = labels
    return f"{', the '.join(head)} and the {last}" if head else last


class GraspMulti(Task):
    name = "grasp_multi"
    time_limit_s = 45.0
    instruction_template = "put the {objects} into the basket one after another"
    variants = VARIANTS

    def populate(self, scene, variant, rng):
        objects = GRASP_SETS.get(variant, GRASP_SETS["default"])
        chosen = [objects[k] for k in rng.choice(len(objects), 2 + rng.integers(2), replace=False)]
        scene.meta["targets"] = [thing.key for thing in chosen]
        for thing in (*chosen, BASKET):
            scene.add(thing)

    def place(self, model, data, rng, layout, region, meta):
        """The basket near the centre of the diagonally opposite region; the first object in ``region``, the
        others in the two remaining regions (region ^ 1, region ^ 2)."""
        basket = self.fix(model, data, layout, BASKET.key, BASKET, 3 - region)
        targets = meta["targets"]
        for key, where in zip(targets, (region, region ^ 1, region ^ 2), strict=False):
            self.put(model, data, rng, layout, key, CATALOGUE[key], where)
        labels = [CATALOGUE[key].label for key in targets]
        return {
            "target": targets[0],
            "target_object": targets[0],
            "targets": targets,
            "labels": labels,
            "objects": _enumerate(labels),
            "receptacle": receptacle(BASKET, basket, BASKET_INNER, BASKET_HEIGHT),
        }

    def success(self, model, data, info):
        missing = []
        for key, label in zip(info["targets"], info["labels"], strict=True):
            ok, why = in_receptacle(model, data, key, label, info["receptacle"])
            if not ok:
                missing.append(why)
        if missing:
            n = len(info["targets"])
            return False, f"{n - len(missing)} of {n} objects placed; " + "; ".join(missing)
        return True, None
