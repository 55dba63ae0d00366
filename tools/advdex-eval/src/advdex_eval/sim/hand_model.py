"""One simulated hand's native vector <-> its mocap target, joint positions and actuator controls."""

from __future__ import annotations

import functools
from collections.abc import Callable

import mujoco
import numpy as np

from advdex_common import jaas
from advdex_common.embodiments import get_embodiment
from advdex_common.embodiments.base import jaas_to_wrist, native_to_pose, wrist_to_jaas
from advdex_common.errors import InputError
from advdex_eval.sim.limits import PANDA, Clipping, MotionLimits, Targets
from advdex_eval.sim.mjcf import WRIST_JOINT, WRIST_TARGET, WRIST_WELD
from advdex_eval.sim.trees import hand_description
from advdex_eval.sim.wrist_force import WristForceLimit

# Hand target updates per control step (drive): the wrist target and finger set-points move from the last command
# to the new one in this many even steps (100 Hz at 10 Hz control). Set all at once, the 10 Hz command jerked the
# wrist at up to 149 m/s^2 in a 0.15 m/s move (9 m/s^2 ramped) and shook held objects out of the hands.
COMMAND_UPDATES = 10


@functools.cache
def _update_schedule(steps: int) -> tuple[tuple[int, ...], np.ndarray]:
    """The physics steps between target updates, ``steps`` in min(COMMAND_UPDATES, steps) parts as even as can
    be (the longer ones first), and the fraction of the ramp done after each (read-only)."""
    parts = min(COMMAND_UPDATES, steps)
    counts = tuple(steps // parts + (k < steps % parts) for k in range(parts))
    fractions = np.cumsum(counts) / steps
    fractions.flags.writeable = False
    return counts, fractions


class HandModel:
    """A hand of ``embodiment`` ("mano", "dexh13", "gripper") and ``side`` inside a compiled model, its names
    prefixed by ``prefix`` (as attached into a scene).

    Native vectors are one hand's: mano 51 (transl, global_orient, hand_pose in MANO order; the wrist body sits at
    J0 = transl + the template's J0), dexh13 19 and gripper 7 (native wrist frame pose as position + axis-angle,
    then the actuated joints in native order). The wrist pose is in the world frame."""

    def __init__(self, model: mujoco.MjModel, embodiment: str, side: str = "right", prefix: str = ""):
        self.embodiment = get_embodiment(embodiment)
        self.side = side
        self.is_mano = embodiment == "mano"
        tree = hand_description(embodiment, side)

        def find(kind: mujoco.mjtObj, name: str) -> int:
            index = mujoco.mj_name2id(model, kind, prefix + name)
            if index < 0:
                raise InputError(f"the model has no {kind.name.removeprefix('mjOBJ_').lower()} {prefix + name!r}")
            return index

        self.root = find(mujoco.mjtObj.mjOBJ_BODY, tree.root)
        self.mocap = int(model.body_mocapid[find(mujoco.mjtObj.mjOBJ_BODY, WRIST_TARGET)])
        free = find(mujoco.mjtObj.mjOBJ_JOINT, WRIST_JOINT)
        self.free_qpos, self.free_dof = int(model.jnt_qposadr[free]), int(model.jnt_dofadr[free])
        if self.is_mano:  # native joints = the JAAS Euler slots, one hinge each
            names = [f"{joint.replace('.', '_')}_{axis}" for joint in jaas.JOINTS for axis in "xyz"]
        else:
            names = list(self.embodiment.joint_names)
        joints = [find(mujoco.mjtObj.mjOBJ_JOINT, name) for name in names]
        self.qpos = model.jnt_qposadr[joints]
        self.ctrl = np.array([find(mujoco.mjtObj.mjOBJ_ACTUATOR, name) for name in names])
        # the wrist moves as a Panda's end effector can, each control at its joint's speed (the description's)
        self.limits = MotionLimits(PANDA, np.array([tree.joint(name).velocity for name in names]))
        passive = [j for j in tree.joints if j.coupling is not None]
        self.passive_qpos = model.jnt_qposadr[[find(mujoco.mjtObj.mjOBJ_JOINT, j.name) for j in passive]]
        self.passive_driver = np.array([names.index(j.coupling.joint) for j in passive], int)
        self.passive_ratio = np.array([j.coupling.ratio for j in passive])
        self.passive_offset = np.array([j.coupling.offset for j in passive])
        self.dofs = np.flatnonzero(model.body_rootid[model.dof_bodyid] == self.root)  # free joint + fingers
        # the arm pushes no harder than a real one (sim.wrist_force): the weld alone would push through anything
        weld = find(mujoco.mjtObj.mjOBJ_EQUALITY, WRIST_WELD)
        self.wrist_force = WristForceLimit(weld, self.root, self.mocap, float(model.body_subtreemass[self.root]))

    def _split(self, native) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """native -> (wrist rotation (3, 3), wrist position (3,), joint values in model order)."""
        native = np.asarray(native, np.float64)
        if native.shape != (self.embodiment.native_dim,):
            raise InputError(f"{self.embodiment.name}: expected one native hand of {self.embodiment.native_dim}")
        if self.is_mano:
            hand = self.embodiment.hand_to_jaas(native, self.side)
            rotation, position = jaas_to_wrist(hand)
            return rotation, position, hand[jaas.FINGER_JOINTS]
        rotation, position = native_to_pose(native)
        return rotation, position, native[6:]

    def _targets_of(self, native) -> Targets:
        """native -> the targets that command it: wrist position, wrist quaternion (w first), controls."""
        rotation, position, q = self._split(native)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, rotation.reshape(9))
        return position, quat, q

    def _set_target(self, data: mujoco.MjData, targets: Targets) -> None:
        data.mocap_pos[self.mocap], data.mocap_quat[self.mocap], data.ctrl[self.ctrl] = targets

    def set_native(self, data: mujoco.MjData, native) -> None:
        """Teleport the hand to a pose: mocap target, free joint and joint positions (passive joints coupled),
        velocities zeroed, and the actuators commanded to hold it. Call mj_forward before reading positions."""
        position, quat, q = targets = self._targets_of(native)
        self._set_target(data, targets)
        data.qpos[self.free_qpos : self.free_qpos + 3] = position
        data.qpos[self.free_qpos + 3 : self.free_qpos + 7] = quat
        data.qpos[self.qpos] = q
        data.qpos[self.passive_qpos] = self.passive_ratio * q[self.passive_driver] + self.passive_offset
        data.qvel[self.dofs] = 0.0

    def command(self, data: mujoco.MjData, native) -> None:
        """Drive the hand toward a pose: the wrist's mocap target and the position actuators' controls, set at
        once and not limited (``drive`` is the low-level controller)."""
        self._set_target(data, self._targets_of(native))

    def drive(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        native,
        steps: int,
        margin: Callable[[mujoco.MjData, np.ndarray], np.ndarray] | None = None,
        watch: Callable[[mujoco.MjData], None] | None = None,
    ) -> Clipping:
        """Run ``steps`` physics steps driving the hand to ``native`` as a robot's low-level controller does (one
        control step of TaskEnv): the command is limited to what the arm and the finger actuators can do in the
        step (``self.limits``), then the targets ramp from the last command to the limited one in COMMAND_UPDATES
        even updates and end on it, each wrist target held back where the weld would push past the arm's force
        limits (``self.wrist_force``). Returns the step's Clipping (the command's excess over each limit).
        ``margin(data, controls)``: the controls to execute for the commanded ones (``sim.grasp_margin``);
        ``watch(data)`` is called after each target update's physics steps (``object_speed``)."""
        start = self.targets(data)
        velocity = data.qvel[self.free_dof : self.free_dof + 6]
        wanted = self._targets_of(native)
        if margin is not None:
            wanted = (*wanted[:2], margin(data, wanted[2]))
        end, clipping = self.limits.limit(start, wanted, velocity, steps * model.opt.timestep)
        counts, fractions = _update_schedule(steps)
        positions, quats, controls = self.ramp(start, end, fractions)
        for k, count in enumerate(counts):
            position, quat, held = positions[k], quats[k], False
            while count:
                held_position, held_quat, pushing = self.wrist_force(data, position, quat)
                held = held or held_position is not position or held_quat is not quat
                self._set_target(data, (held_position, held_quat, controls[k]))
                steps = 1 if pushing else count
                mujoco.mj_step(model, data, nstep=steps)
                count -= steps
            if held and k + 1 < len(counts):
                # the rest of the ramp from where the target was held: sent back onto the planned ramp at once,
                # the weld jerked the hand by the whole shortfall (659 N in one step tossed a box out of a grip)
                rest = (fractions[k + 1 :] - fractions[k]) / (1.0 - fractions[k])
                positions[k + 1 :], quats[k + 1 :], _ = self.ramp((held_position, held_quat, controls[k]), end, rest)
            if watch is not None:
                watch(data)
        return clipping

    def targets(self, data: mujoco.MjData) -> Targets:
        """The hand's targets now (copies): wrist position, wrist quaternion (w first), actuator controls."""
        return data.mocap_pos[self.mocap].copy(), data.mocap_quat[self.mocap].copy(), data.ctrl[self.ctrl].copy()

    @staticmethod
    def ramp(start: tuple, end: tuple, fractions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The targets ``fractions`` (n,) of the way from ``start`` to ``end`` (two ``targets``), one row each:
        positions and controls linearly, the quaternion normalised along the shorter arc."""
        (p0, q0, u0), (p1, q1, u1) = start, end
        q1 = q1 if q0 @ q1 >= 0 else -q1
        f = fractions[:, None]
        quats = q0 + f * (q1 - q0)
        norms = np.sqrt([quat.dot(quat) for quat in quats])  # each as np.linalg.norm computes it
        return p0 + f * (p1 - p0), quats / norms[:, None], u0 + f * (u1 - u0)

    def read_native(self, data: mujoco.MjData) -> np.ndarray:
        """The hand's native vector now: its wrist frame from the root body's pose, joints from qpos.

        A robot's wrist rotation is MuJoCo's own rotation vector of the body's quaternion (mju_quat2Vel: angle
        in [0, pi], the vector pose_to_native gives, to rounding) in microseconds, not through the batched
        conversions (a third of a millisecond for one pose); it is read at every control step."""
        q = data.qpos[self.qpos]
        if not self.is_mano:
            axis_angle = np.empty(3)
            mujoco.mju_quat2Vel(axis_angle, data.xquat[self.root], 1.0)
            return np.concatenate([data.xpos[self.root], axis_angle, q])
        rotation, position = data.xmat[self.root].reshape(3, 3), data.xpos[self.root]
        hand = np.zeros(jaas.HAND_DIM)
        hand[jaas.WRIST], hand[jaas.FINGER_JOINTS] = wrist_to_jaas(rotation, position), q
        return self.embodiment.hand_from_jaas(hand, self.side)[0]
