"""MuJoCo models of the three embodiments (DexH13, the canonical human hand, a parallel gripper), generated from
advdex-common's kinematic descriptions, and the mapping of their native vectors to the simulator's state
(docs/sim-models.md)."""

from advdex_eval.sim.hand_model import HandModel
from advdex_eval.sim.limits import PANDA, ArmLimits, Clipping, MotionLimits
from advdex_eval.sim.mjcf import (
    IMPRATIO,
    WELD_SOLIMP,
    WELD_SOLREF,
    WRIST_JOINT,
    WRIST_TARGET,
    WRIST_WELD,
    hand_mjcf,
    hand_options,
    hand_spec,
)
from advdex_eval.sim.rates import PHYSICS_HZ, TIMESTEP, check_control_hz, substeps
from advdex_eval.sim.style import SKIN_TONES
from advdex_eval.sim.trees import EMBODIMENTS, hand_description, mirror_tree

__all__ = [
    "EMBODIMENTS",
    "IMPRATIO",
    "PANDA",
    "PHYSICS_HZ",
    "SKIN_TONES",
    "TIMESTEP",
    "WELD_SOLIMP",
    "WELD_SOLREF",
    "WRIST_JOINT",
    "WRIST_TARGET",
    "WRIST_WELD",
    "ArmLimits",
    "Clipping",
    "HandModel",
    "MotionLimits",
    "check_control_hz",
    "hand_description",
    "hand_mjcf",
    "hand_options",
    "hand_spec",
    "mirror_tree",
    "substeps",
]
