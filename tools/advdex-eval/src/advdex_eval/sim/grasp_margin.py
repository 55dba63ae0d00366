"""The grasp margin: a finger's flexion set-points closed past the commanded pose while the finger touches an
object (docs/advdex-eval.md, "Grasp margin").

Observed states as commands (human data has no commanded action: docs/store.md, "Actions") put the fingers where
they stopped, at the object's surface, and position servos aimed at the surface hold it with almost no force. A
robot's grasp command closes past the surface, and that excess is what squeezes. ``GraspMargin`` restores it in
execution: while any collision geom of a finger touches a body that is not the hand's and that physics moves (an
object, not the table), every flexion control of that finger is moved ``margin`` past its commanded value in
its closing direction, within the actuator's range; the other controls are left as commanded.

Fingers are the subtrees of the hand's root body (the palm), so a gripper's two jaws, one riding on the other, are
one finger. A control's flexion and closing direction come from the model: a flexion joint rests, in the hand's
open pose (the embodiment's native form of the flat JAAS hand, every finger slot 0), in the outer third of its
range and closes toward the far limit (a finger bends about 90 degrees and overextends little; a gripper rests
open); abduction and twist joints rest mid-range and get no margin. ``margin`` is in JAAS radians of flexion: a
joint mapped onto its JAAS slots with gain g (docs/jaas.md, "Mapping files") moves margin / |g| of its own units
(the gripper's width, 1 m of which is 12.5 rad of JAAS flexion, closes margin / 12.5 m).
"""

from __future__ import annotations

import mujoco
import numpy as np

from advdex_common import jaas
from advdex_common.embodiments.base import wrist_to_jaas
from advdex_eval.sim.hand_model import HandModel

FLEXION_REST = 1 / 3  # a flexion joint's open pose lies within this fraction of its range from one limit


def open_controls(model: mujoco.MjModel, hand: HandModel) -> np.ndarray:
    """The hand's controls (model order) in its open pose: the flat JAAS hand through the embodiment."""
    flat = np.zeros(jaas.JAAS_DIM)
    flat[jaas.hand_slice("right")][jaas.WRIST] = wrist_to_jaas(np.eye(3), np.zeros(3))
    native, _ = hand.embodiment.from_jaas(flat, jaas.mask_of("right"))
    data = mujoco.MjData(model)
    hand.set_native(data, native[: hand.embodiment.native_dim])
    return data.qpos[hand.qpos].copy()


def closing_directions(model: mujoco.MjModel, hand: HandModel) -> np.ndarray:
    """(controls,) +1 or -1: the direction in which each flexion control closes the hand; 0: not a flexion joint."""
    lower, upper = model.actuator_ctrlrange[hand.ctrl].T
    rest = open_controls(model, hand)
    below, above = rest - lower, upper - rest
    near = np.minimum(below, above) <= FLEXION_REST * (upper - lower)
    return np.where(near, np.sign(above - below), 0.0)


def jaas_gains(hand: HandModel) -> np.ndarray:
    """(controls,) JAAS radians of flexion per unit of each control: the mean |gain| of the slots its joint drives
    (the human hand's controls are its JAAS slots: 1)."""
    if hand.is_mano:
        return np.ones(len(hand.ctrl))
    gain = np.abs(hand.embodiment.gain)
    return np.array([row[row > 0].mean() for row in gain])


def finger_of_bodies(model: mujoco.MjModel, hand: HandModel) -> np.ndarray:
    """(bodies,) the finger (child of the hand's root body, numbered in model order) each body belongs to; -1
    for the root and every body outside the hand."""
    fingers = [b for b in range(model.nbody) if model.body_parentid[b] == hand.root and b != hand.root]
    finger = np.full(model.nbody, -1)
    for b in range(model.nbody):  # a parent's id is below its child's: a parent's finger is known first
        parent = model.body_parentid[b]
        finger[b] = fingers.index(b) if b in fingers else (finger[parent] if parent != hand.root else -1)
    return finger


class GraspMargin:
    """The margin of one hand in a compiled model; ``margin(data, controls)`` is what ``HandModel.drive`` applies
    to a command's finger controls (model order)."""

    def __init__(self, model: mujoco.MjModel, hand: HandModel, margin: float):
        body_finger = finger_of_bodies(model, hand)
        self.fingers = int(body_finger.max()) + 1
        self.geom_finger = body_finger[model.geom_bodyid]
        # an object: a body outside the hand that physics moves (its weld has joints: not the world, a table, or a
        # mocap receptacle the task places)
        movable = (model.body_rootid != hand.root) & (model.body_dofnum[model.body_weldid] > 0)
        self.geom_object = movable[model.geom_bodyid]
        self.control_finger = body_finger[model.jnt_bodyid[model.actuator_trnid[hand.ctrl, 0]]]
        self.closing = closing_directions(model, hand)
        self.push = self.closing * margin / jaas_gains(hand)
        self.lower, self.upper = model.actuator_ctrlrange[hand.ctrl].T.copy()

    def touching(self, data: mujoco.MjData) -> np.ndarray:
        """(fingers,) bool: whether each finger is in contact with an object now (the last physics step's)."""
        contact = data.contact
        geoms = contact.geom[contact.exclude == 0]
        finger, other = self.geom_finger[geoms], self.geom_object[geoms]
        hits = np.concatenate([finger[other[:, 1], 0], finger[other[:, 0], 1]])
        touching = np.zeros(self.fingers, bool)
        touching[hits[hits >= 0]] = True
        return touching

    def __call__(self, data: mujoco.MjData, controls: np.ndarray) -> np.ndarray:
        """The controls to execute for the commanded ``controls``: flexion controls of touching fingers moved
        toward closing by the margin, up to the actuator's limit (a control already past it is not moved back)."""
        push = np.where(self.touching(data)[self.control_finger], self.push, 0.0)
        if not push.any():
            return controls
        closed = np.maximum(controls, np.minimum(controls + push, self.upper))
        opened = np.minimum(controls, np.maximum(controls + push, self.lower))
        return np.where(push > 0, closed, np.where(push < 0, opened, controls))
