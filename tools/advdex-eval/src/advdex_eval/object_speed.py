"""How fast the objects of a trial moved beyond what gravity explains (docs/advdex-eval.md, "Implausible speed"):
a simulation artefact (a contact that released an object squeezed in the hand, a collider's phantom contact)
throws an object faster than any hand could. TaskEnv samples every free object 10 times a control step and
keeps, per trial, the largest speed left after taking off what a fall from the object's highest point so far
gives: sqrt(max(0, v^2 - 2 g (z_peak - z))). An object the hand carries, drops or pushes off the table stays
within the arm's speed (1.7 m/s, sim.limits.PANDA); one over IMPLAUSIBLE_SPEED was thrown by the physics."""

from __future__ import annotations

import mujoco
import numpy as np

IMPLAUSIBLE_SPEED = 2.5  # m/s: the arm's 1.7 m/s, plus what a turning wrist and closing fingers can add
GRAVITY = 9.81


class ObjectSpeed:
    """The free objects of a model (bodies on a free joint outside ``hand_root``'s tree) and, since ``reset``, the
    largest speed of any of them beyond what falling explains (``__call__`` samples it)."""

    def __init__(self, model: mujoco.MjModel, hand_root: int):
        free = [
            j
            for j in range(model.njnt)
            if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE
            and model.body_rootid[model.jnt_bodyid[j]] != model.body_rootid[hand_root]
        ]
        self.bodies = np.array([model.jnt_bodyid[j] for j in free], int)
        self.names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(b)) for b in self.bodies]
        self.dofs = np.array([model.jnt_dofadr[j] + axis for j in free for axis in range(3)], int)

    def reset(self, data: mujoco.MjData) -> None:
        self.peak_z = data.xpos[self.bodies, 2].copy()
        self.top, self.which = 0.0, None

    def __call__(self, data: mujoco.MjData) -> None:
        if not len(self.bodies):
            return
        z = data.xpos[self.bodies, 2]
        np.maximum(self.peak_z, z, out=self.peak_z)
        velocity = data.qvel[self.dofs].reshape(-1, 3)
        speed2 = np.einsum("ij,ij->i", velocity, velocity)
        if speed2.max() <= self.top * self.top:  # what falling explains only lowers it: no new maximum
            return
        excess2 = speed2 - 2.0 * GRAVITY * (self.peak_z - z)
        k = int(np.argmax(excess2))
        if excess2[k] > self.top * self.top:
            self.top, self.which = float(np.sqrt(excess2[k])), self.names[k]

    def fields(self) -> dict:
        """A trial's record fields: ``object_speed_max`` (m/s, beyond falling), the object that reached it
        (``object_speed_body``) and ``implausible_speed`` (over IMPLAUSIBLE_SPEED)."""
        return {
            "object_speed_max": round(self.top, 3),
            "object_speed_body": self.which,
            "implausible_speed": self.top > IMPLAUSIBLE_SPEED,
        }
