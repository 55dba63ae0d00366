"""The URDF the fingertip mapping solves on (generated from the DexH13's one description) has the simulator's
kinematics: pinocchio's forward kinematics of it equals MuJoCo's model of the hand, link by link and tip by tip."""

from __future__ import annotations

import mujoco
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from advdex_common.description import load_hand_description
from advdex_common.embodiments import get_embodiment
from advdex_eval.sim import HandModel, hand_spec
from advdex_retarget.solver import PointSolver

TREE = load_hand_description("dexh13")
LINKS = tuple(link.name for link in TREE.links if link.name != TREE.root)
SOLVER = PointSolver(TREE, LINKS)
MODEL = hand_spec("dexh13").compile()
HAND = HandModel(MODEL, "dexh13")
DEXH13 = get_embodiment("dexh13")


def mujoco_points(q: np.ndarray) -> np.ndarray:
    """The links' positions (bodies; tips: their sites) in the palm's frame, the palm at the world origin."""
    data = mujoco.MjData(MODEL)
    HAND.set_native(data, np.concatenate([np.zeros(6), q]))
    mujoco.mj_forward(MODEL, data)
    return np.stack([data.site(n).xpos if n.endswith("_tip") else data.body(n).xpos for n in LINKS])


@settings(max_examples=25, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=13, max_size=13))
def test_pinocchio_on_the_generated_urdf_agrees_with_mujoco_to_a_micrometre(fractions):
    q = DEXH13.lower + np.asarray(fractions) * (DEXH13.upper - DEXH13.lower)
    np.testing.assert_allclose(SOLVER.points(q), mujoco_points(q), atol=1e-6)


def test_the_solver_drives_the_actuated_joints_and_couples_the_passive_ones():
    assert SOLVER.joint_names == DEXH13.joint_names
    q = np.full(13, 0.7)
    bent = SOLVER.full_qpos(q)
    names = SOLVER.robot.dof_joint_names
    for finger in ("index", "middle", "ring"):
        assert bent[names.index(f"{finger}_3")] == bent[names.index(f"{finger}_2")] == 0.7
