"""How fast a simulated hand may follow its commands: the wrist as the end effector of a real 7-DoF arm, each
finger set-point at its actuator's speed (docs/sim-models.md, "Motion limits").

``HandModel.drive`` limits every control step's command here before its ramp drives toward it, so every policy
goes through the limits; a command beyond them is clipped, and the step's ``Clipping`` says by how much."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import mujoco
import numpy as np


@dataclass(frozen=True)
class ArmLimits:
    """Cartesian limits of an arm's end effector: translation in m/s and m/s^2, rotation in rad/s and rad/s^2."""

    speed: float
    acceleration: float
    angular_speed: float
    angular_acceleration: float


# Franka Emika Panda, the arm most robot-learning setups use: the Cartesian limits of the Franka Control
# Interface ("Robot and interface specifications", Limits for Panda; libfranka's rate limiter uses them too).
# Its jerk limits (6500 m/s^3, 12500 rad/s^3) are not applied: at 10 Hz commands the weld's 10 ms lag and the
# ramp already spread each change of velocity over the step.
PANDA = ArmLimits(speed=1.7, acceleration=13.0, angular_speed=2.5, angular_acceleration=25.0)


class Clipping(NamedTuple):
    """How far one control step's command asked past each limit, as requested / allowed (over 1: clipped).
    ``wrist_speed`` and ``wrist_acceleration`` take the larger of translation and rotation; ``finger_speed``
    the largest over the joints."""

    wrist_speed: float
    wrist_acceleration: float
    finger_speed: float

    @property
    def clipped(self) -> bool:
        return max(self) > 1.0


Targets = tuple[np.ndarray, np.ndarray, np.ndarray]  # wrist position, wrist quaternion (w first), controls


def clip_norm(vector: np.ndarray, limit: float) -> np.ndarray:
    """``vector`` scaled down to length ``limit`` when it is longer (its direction kept)."""
    length = float(np.linalg.norm(vector))
    return vector * (limit / length) if length > limit else vector


def limit_velocity(wanted: np.ndarray, now: np.ndarray, speed: float, change: float) -> np.ndarray:
    """The velocity closest to ``wanted`` within ``change`` of ``now`` (acceleration x period) and within
    ``speed``. Scaling into the speed ball is a projection onto a convex set that holds ``now`` (when ``now`` is
    within it), so it does not undo the acceleration limit."""
    return clip_norm(now + clip_norm(wanted - now, change), speed)


@dataclass(frozen=True)
class MotionLimits:
    """An arm's limits for the wrist and the actuators' speeds (one per control, the native joints' order)."""

    arm: ArmLimits
    finger_speeds: np.ndarray

    def limit(self, start: Targets, wanted: Targets, velocity: np.ndarray, period: float) -> tuple[Targets, Clipping]:
        """The targets one control step of ``period`` s can reach from ``start`` (the last command) toward
        ``wanted``, the wrist moving at ``velocity`` now (the free joint's: world linear, body angular), and the
        step's Clipping. What is within the limits (the wrist, the fingers) comes back as wanted, the same bits."""
        (p0, q0, u0), (p1, q1, u1) = start, wanted
        arm, norm = self.arm, np.linalg.norm
        linear = (p1 - p0) / period
        angular = np.empty(3)
        mujoco.mju_subQuat(angular, q1, q0)  # q0 * exp(angular) = q1, the shorter way, in q0's (the body's) frame
        angular /= period
        reach = self.finger_speeds * period
        clipping = Clipping(
            wrist_speed=float(max(norm(linear) / arm.speed, norm(angular) / arm.angular_speed)),
            wrist_acceleration=float(
                max(
                    norm(linear - velocity[:3]) / (arm.acceleration * period),
                    norm(angular - velocity[3:]) / (arm.angular_acceleration * period),
                )
            ),
            finger_speed=float((np.abs(u1 - u0) / reach).max(initial=0.0)),
        )
        if max(clipping.wrist_speed, clipping.wrist_acceleration) > 1.0:
            linear = limit_velocity(linear, velocity[:3], arm.speed, arm.acceleration * period)
            angular = limit_velocity(angular, velocity[3:], arm.angular_speed, arm.angular_acceleration * period)
            p1, q1 = p0 + linear * period, q0.copy()
            mujoco.mju_quatIntegrate(q1, angular, period)
        if clipping.finger_speed > 1.0:
            u1 = u0 + np.clip(u1 - u0, -reach, reach)
        return (p1, q1, u1), clipping
