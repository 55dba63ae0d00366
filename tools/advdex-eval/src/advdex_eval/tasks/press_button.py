"""press_button: press a spring-loaded button beyond 80% of its travel (the paper's Table 3, "Press Button";
human-only in training). The cap slides on a joint with a spring (BUTTON_STIFFNESS, preloaded BUTTON_PRELOAD
against its upper limit) and BUTTON_TRAVEL of travel; the deepest press at any control step counts."""

from __future__ import annotations

import mujoco
import numpy as np

from advdex_eval.tasks.objects import BUTTON_PRELOAD, BUTTON_STIFFNESS, BUTTON_TRAVEL, CAP, CAP_Z, HOUSING
from advdex_eval.tasks.task import Task

PRESSED = 0.8  # fraction of the travel
JOINT = "button/press"


def depth(model, data) -> float:
    """How far the button is pressed now, as a fraction of its travel."""
    return float(np.clip(-data.qpos[model.jnt_qposadr[model.joint(JOINT).id]] / BUTTON_TRAVEL, 0.0, 1.0))


class PressButton(Task):
    name = "press_button"
    time_limit_s = 15.0
    instruction_template = "press the {object}"

    def populate(self, scene, variant, rng):
        housing = scene.add(HOUSING)
        cap = scene.add(CAP, "button", free=False, parent=housing)
        cap.pos = [0.0, 0.0, CAP_Z]
        cap.add_joint(
            name=JOINT,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[0.0, 0.0, 1.0],
            range=[-BUTTON_TRAVEL, 0.0],
            stiffness=[BUTTON_STIFFNESS, 0.0, 0.0],
            springref=BUTTON_PRELOAD,
            damping=1.0,
        )

    def place(self, model, data, rng, layout, region, meta):
        """The button (its housing) anywhere in ``region``."""
        position = [*map(float, layout.in_region(region, HOUSING.radius)), 0.0]
        data.mocap_pos[model.body_mocapid[model.body(HOUSING.key).id]] = position
        return {
            "target": "button",
            "target_object": CAP.key,
            "object": CAP.label,
            "button": {"body": "button", "joint": JOINT, "pos": position, "travel": BUTTON_TRAVEL},
        }

    def update(self, model, data, info):
        info["monitor"]["max_depth"] = max(info["monitor"].get("max_depth", 0.0), depth(model, data))

    def success(self, model, data, info):
        pressed = max(info["monitor"].get("max_depth", 0.0), depth(model, data))
        if pressed <= PRESSED:
            return False, f"the button was pressed {100 * pressed:.0f}% of its travel (needs > {100 * PRESSED:.0f}%)"
        return True, None
