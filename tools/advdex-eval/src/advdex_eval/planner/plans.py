"""One plan per task, composed of the skills: what to grasp, where to put it, how to push, press or pour.
A plan is a generator of row blocks (skills.Planner); it reads the task's privileged ``info``."""

from __future__ import annotations

import numpy as np

from advdex_eval.planner.skills import Planner, Rows


def pick_and_place(p: Planner, info: dict) -> Rows:
    """grasp_single, box_doll: the target into the receptacle."""
    box = info["receptacle"]
    yield from p.pick(info["target"], info["target_object"])
    yield from p.place(info["target"], box["pos"], floor=0.0, over=box["height"] + 0.04, key=info["target_object"])


def pick_all(p: Planner, info: dict) -> Rows:
    """grasp_multi: every target into the basket, one after another, each to its own spot along its length."""
    basket = info["receptacle"]
    long_axis = np.array([1.0, 0.0]) if basket["inner"][0] >= basket["inner"][1] else np.array([0.0, 1.0])
    spots = np.linspace(-1, 1, len(info["targets"])) * (max(basket["inner"]) - 0.04)
    for target, spot in zip(info["targets"], spots, strict=True):
        yield from p.pick(target)
        yield from p.place(target, np.asarray(basket["pos"][:2]) + spot * long_axis, floor=0.0,
                           over=basket["height"] + 0.04)  # fmt: skip


PLANS = {"grasp_single": pick_and_place, "box_doll": pick_and_place, "grasp_multi": pick_all}
