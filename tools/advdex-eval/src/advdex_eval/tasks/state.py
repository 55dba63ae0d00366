"""The simulator state the tasks' success tests read: poses, tilt, speed, contacts with the hand or the table,
and whether an object lies inside an open receptacle (docs/tasks.md)."""

from __future__ import annotations

import mujoco
import numpy as np

from advdex_common.errors import InputError
from advdex_eval.sim import WRIST_WELD
from advdex_eval.tasks.scene import HAND_PREFIX

MAX_TILT = 15.0  # degrees: an object tilted less stands upright


def body_id(model: mujoco.MjModel, name: str) -> int:
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name)
    if index < 0:
        raise InputError(f"the model has no body {name!r}")
    return index


def set_pose(model: mujoco.MjModel, data: mujoco.MjData, name: str, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
    """Teleport body ``name``: a mocap fixture or a free object (its velocity zeroed)."""
    index = body_id(model, name)
    mocap = model.body_mocapid[index]
    if mocap >= 0:
        data.mocap_pos[mocap], data.mocap_quat[mocap] = pos, quat
        return
    joint = model.body_jntadr[index]
    if joint < 0 or model.jnt_type[joint] != mujoco.mjtJoint.mjJNT_FREE:
        raise InputError(f"body {name!r} is neither a mocap fixture nor a free object")
    qpos, qvel = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
    data.qpos[qpos : qpos + 3], data.qpos[qpos + 3 : qpos + 7] = pos, quat
    data.qvel[qvel : qvel + 6] = 0.0


def pose(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> np.ndarray:
    """(7,) position + quaternion (w-first) of body ``name`` in the world (after mj_forward / mj_step)."""
    index = body_id(model, name)
    return np.concatenate([data.xpos[index], data.xquat[index]])


def tilt(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> float:
    """Angle (degrees) between the body's z axis and the world's."""
    return float(np.degrees(np.arccos(np.clip(data.xmat[body_id(model, name)][8], -1.0, 1.0))))


def speed(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> float:
    """Linear speed (m/s) of a free body."""
    dof = model.jnt_dofadr[model.body_jntadr[body_id(model, name)]]
    return float(np.linalg.norm(data.qvel[dof : dof + 3]))


def hand_bodies(model: mujoco.MjModel) -> np.ndarray:
    """(nbody,) bool: the bodies of the hand (the tree welded to the wrist target)."""
    weld = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, HAND_PREFIX + WRIST_WELD)
    return model.body_rootid == model.body_rootid[model.eq_obj2id[weld]]


def touching(model: mujoco.MjModel, data: mujoco.MjData, name: str, others: np.ndarray) -> bool:
    """Whether body ``name`` is in contact with any body flagged in ``others`` ((nbody,) bool)."""
    n = data.ncon
    if n == 0:
        return False
    bodies = model.geom_bodyid[np.stack([data.contact.geom1[:n], data.contact.geom2[:n]])]
    index = body_id(model, name)
    return bool(np.any((bodies[0] == index) & others[bodies[1]]) or np.any((bodies[1] == index) & others[bodies[0]]))


def support(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> float:
    """The normal force (N) the world's static geoms (the table, fixtures on the world body) exert on body
    ``name``, summed over the active contacts between them."""
    index, total, wrench = body_id(model, name), 0.0, np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        bodies = {int(model.geom_bodyid[contact.geom1]), int(model.geom_bodyid[contact.geom2])}
        if bodies == {index, 0} and contact.efc_address >= 0:
            mujoco.mj_contactForce(model, data, i, wrench)
            total += wrench[0]
    return total


def held(model: mujoco.MjModel, data: mujoco.MjData, name: str) -> bool:
    """Whether the hand touches body ``name``."""
    return touching(model, data, name, hand_bodies(model))


def in_tray(xyz: np.ndarray, tray_pose: np.ndarray, inner: tuple[float, float], height: float) -> tuple[bool, str]:
    """Whether a point (an object's centre) is inside an open box at ``tray_pose`` (7,) with ``inner`` half
    extents and walls ``height`` tall: within the inner walls and below the rim. Says where it is otherwise."""
    inverse, local = np.empty(4), np.empty(3)  # MuJoCo's quaternion functions: checked at every control step
    mujoco.mju_negQuat(inverse, tray_pose[3:])
    mujoco.mju_rotVecQuat(local, np.asarray(xyz, np.float64) - tray_pose[:3], inverse)
    outside = np.abs(local[:2]) - inner
    if np.any(outside > 0):
        return False, f"{100 * outside.max():.1f} cm outside its walls"
    if local[2] > height:
        return False, f"{100 * (local[2] - height):.1f} cm above its rim"
    return True, ""


def upright(model: mujoco.MjModel, data: mujoco.MjData, name: str, label: str) -> tuple[bool, str | None]:
    """Whether body ``name`` stands upright (tilted under MAX_TILT); else why not."""
    angle = tilt(model, data, name)
    return (
        (True, None) if angle < MAX_TILT else (False, f"the {label} is tilted {angle:.0f} degrees (max {MAX_TILT:.0f})")
    )


def receptacle(thing, position: list[float], inner: tuple[float, float], height: float) -> dict:
    """The info entry of an open box: its body, position, label, inner half extents and wall height."""
    return {"body": thing.key, "pos": position, "label": thing.label, "inner": list(inner), "height": height}


def in_receptacle(model, data, name: str, label: str, receptacle: dict) -> tuple[bool, str | None]:
    """Whether object ``name`` (its centre of mass) is inside an open box of the info's ``receptacle`` and let
    go of; else why not."""
    box = pose(model, data, receptacle["body"])
    inside, where = in_tray(data.xipos[model.body(name).id], box, receptacle["inner"], receptacle["height"])
    if not inside:
        return False, f"the {label} is not in the {receptacle['label']}: {where}"
    if held(model, data, name):
        return False, f"the {label} is in the {receptacle['label']} but still held"
    return True, None
