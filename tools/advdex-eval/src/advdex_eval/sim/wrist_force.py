"""How hard the arm may push at the wrist (docs/sim-models.md, "Wrist force"): the weld that drives the wrist has
no force limit of its own, so a target below what the hand touches pressed objects into the table with 1-4 kN
and up to 5 cm of penetration, which the contacts then released as a throw (a can at 8.7 m/s, 5 m away). A real
arm's controller stops pushing well before that; ``WristForceLimit`` holds the wrist's target back to where the
weld's force and torque stay within the limits. It acts where the weld pushes harder than moving the hand freely
needs (its weight and the arm's top acceleration), and then ``HandModel.drive`` applies it at every physics step;
a hand moving freely is driven as before, at the 10 target updates of a control step."""

from __future__ import annotations

import mujoco
import numpy as np

# A Panda pushing with its end effector: its payload is 3 kg and its default collision thresholds are 20-100 N,
# 10-30 N m (franka_ros' setCollisionBehavior). The scripted planner's lifts, pushes, presses and pours need at
# most 50 N and 20 N m (p99.9 of the weld over 5 DexH13 trials of each task, tool_use's 127 N aside).
FORCE_LIMIT, TORQUE_LIMIT = 100.0, 30.0  # N, N m
FREE_ACCELERATION = 1.5 * (9.81 + 13.0)  # m/s^2: gravity and the Panda's 13 m/s^2 (sim.limits), with a margin
LEAST_LEAD = 1e-4  # m: the lead a held target may always grow from (a target on the wrist would stay there)
# m a physics step (1 cm/s) a held target always gains toward the plan's: pressed at the limit, the share alone let
# it gain nothing, and a gripper's jaw wedged on the basket's rim at 100 N stayed there for the rest of the trial
CREEP = 2e-5
# as a plain int: numpy compares an array with the pybind enum element by element in Python (0.4 ms, not 3 us)
EQUALITY = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)


class WristForceLimit:
    """The weld ``weld`` (its six constraint rows: force in the world frame, then torque) pulling the body ``root``
    to the mocap target ``mocap``; ``__call__`` gives the next target, moved back toward the wrist when the weld
    pushes past the limits."""

    def __init__(
        self, weld: int, root: int, mocap: int, mass: float, force: float = FORCE_LIMIT, torque: float = TORQUE_LIMIT
    ):
        self.weld, self.root, self.mocap = weld, root, mocap
        self.force, self.torque = force, torque
        self.free_force = mass * FREE_ACCELERATION  # what moving the hand alone takes
        self._start: int | None = None
        self._data: mujoco.MjData | None = None  # the simulation the hold below belongs to
        self.holding = False  # the target is held back, or was at the last call

    def __call__(
        self, data: mujoco.MjData, position: np.ndarray, quat: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, bool]:
        """(position, quaternion, holding): the next target, held back where the weld's last force or torque is
        past its limit; ``holding`` from when the weld pushes harder than the free hand needs until the target has
        caught up with the plan's (the caller applies this at every physics step meanwhile: between target
        updates the weld could build kilonewtons). While holding, the target's lead may grow by at most
        FORCE_LIMIT / max(force, free_force) a step: were it let go at once when the pressing eased, the weld would
        jerk the pressed hand the whole shortfall (1.1 kN in one step tossed a box out of the grip)."""
        if data is not self._data:  # a new simulation (TaskEnv's reset makes a new MjData)
            self._data, self.holding = data, False
        start = self._rows(data)
        if start is None:  # no constraint step yet (a reset's first update)
            return position, quat, False
        wrench = data.efc_force[start : start + 6]
        force, torque = float(np.sqrt(wrench[:3] @ wrench[:3])), float(np.sqrt(wrench[3:] @ wrench[3:]))
        self.holding = self.holding or force > self.free_force
        if self.holding:
            held = self._held_position(data, position, self.force / max(force, self.free_force))
            self.holding = held is not position or force > self.free_force
            position = held
        if torque > self.torque:
            quat = self._held_quat(data, quat, self.torque / torque)
        return position, quat, self.holding or torque > self.torque

    def _rows(self, data: mujoco.MjData) -> int | None:
        """The first of the weld's six constraint rows: equality rows come first and stay put while the model's
        equalities do, so the last one found is checked before it is looked for again."""
        start = self._start
        if (
            start is None
            or start + 6 > data.nefc
            or data.efc_id[start] != self.weld
            or data.efc_type[start] != EQUALITY
        ):
            rows = np.flatnonzero((data.efc_type == EQUALITY) & (data.efc_id == self.weld))
            start = self._start = int(rows[0]) if len(rows) == 6 else None
        return start

    def _held_position(self, data: mujoco.MjData, position: np.ndarray, share: float) -> np.ndarray:
        """The target no farther from the wrist than ``share`` of the current target's lead: the weld's pull grows
        with the lead, so the force it gave at that lead times ``share`` is the limit."""
        wrist = data.xpos[self.root]
        allowed = share * max(float(np.linalg.norm(data.mocap_pos[self.mocap] - wrist)), LEAST_LEAD) + CREEP
        lead = position - wrist
        length = float(np.linalg.norm(lead))
        return wrist + lead * (allowed / length) if length > allowed else position

    def _held_quat(self, data: mujoco.MjData, quat: np.ndarray, share: float) -> np.ndarray:
        """The target turned back toward the wrist's orientation likewise (angles from ``mju_subQuat``)."""
        wrist, now = data.xquat[self.root], data.mocap_quat[self.mocap]
        turn_now, turn = np.empty(3), np.empty(3)
        mujoco.mju_subQuat(turn_now, now, wrist)
        mujoco.mju_subQuat(turn, quat, wrist)
        allowed, angle = share * float(np.linalg.norm(turn_now)), float(np.linalg.norm(turn))
        if angle <= allowed:
            return quat
        held = wrist.copy()
        mujoco.mju_quatIntegrate(held, turn * (allowed / angle), 1.0)
        return held
