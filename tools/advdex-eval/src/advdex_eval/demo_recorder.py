"""The recorder of ``advdex-eval demos`` (docs/advdex-eval.md, "Demonstrations"): the runner's watcher that
records every control step of an episode from the simulator and writes a successful episode as one native
``.npz`` that ``jaas-map`` reads (MANO parameters for the human hand, ``qpos`` for the DexH13 and the gripper, with
the camera images, the target object's points and pose, the instruction, and for the human hand the fingertip
contact forces as ``tactile``, like the paper's glove)."""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from advdex_common.errors import InputError
from advdex_common.files import write_npz
from advdex_common.jaas import FINGERS
from advdex_eval.runner.video import Camera

DEMO_STREAM = zlib.crc32(b"advdex-eval demos")  # the demonstrations' own seed stream (episode seeds, label noise)
FAILURES = "failures"  # the folder of failed episodes (--keep-failures)


def file_name(task: str, k: int) -> str:
    return f"{task}-{k:04d}.npz"


@dataclass(frozen=True)
class RecordSettings:
    """What the Recorder writes, and where (the watcher argument of the runner's WorkerConfig)."""

    staging: str  # directory the files are written into (the run moves the kept ones into --out)
    labels: str = "glove"  # glove | video (human only)
    domain: str = "human_glove"
    keep_failures: bool = False  # also write failed episodes (under FAILURES/)
    seed: int = 0  # the run's --seed (written into the files)


def fingertip_geoms(model, prefix: str = "right/") -> list[np.ndarray]:
    """The geoms of each fingertip link (the bodies that carry ``<finger>_tip`` sites), thumb..pinky."""
    import mujoco

    out = []
    for finger in FINGERS:
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{prefix}{finger}_tip")
        if site < 0:
            raise InputError(f"the model has no site {prefix}{finger}_tip (tactile needs the human hand)")
        out.append(np.flatnonzero(model.geom_bodyid == model.site_bodyid[site]))
    return out


def fingertip_forces(model, data, tips: list[np.ndarray]) -> np.ndarray:
    """(len(tips),) the normal contact force (N) on each fingertip's geoms: mj_contactForce summed over the
    active contacts that involve them (a contact between two fingertips counts for both)."""
    import mujoco

    out = np.zeros(len(tips))
    n = data.ncon
    if not n:
        return out
    geoms = data.contact.geom[:n]
    active = data.contact.efc_address[:n] >= 0
    wrench = np.zeros(6)
    for finger, ids in enumerate(tips):
        for i in np.flatnonzero(active & np.isin(geoms, ids).any(axis=1)):
            mujoco.mj_contactForce(model, data, int(i), wrench)
            out[finger] += wrench[0]
    return out


def camera_world_pose(model, data, name: str = "main") -> np.ndarray:
    """(7,) position + quaternion (w-first) of a camera in the world (MuJoCo cameras look along their -z)."""
    import mujoco

    camera = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, data.cam_xmat[camera])
    return np.concatenate([data.cam_xpos[camera], quat])


class Recorder:
    """The runner's watcher for demonstrations: called after the reset and after every control step, it keeps
    the state of that moment (= the state before the next step's action, as a logger records it); ``finish``
    writes the episode's .npz when it succeeded (or always, with ``keep_failures``)."""

    def __init__(self, config):
        self.settings: RecordSettings = config.watch_argument
        self.fps = float(config.control_hz)
        self.images = Camera(config.image_size)
        self._tips: tuple[object, list[np.ndarray]] | None = None

    def begin(self, trial) -> None:
        self.trial, self.env = trial, None
        self.native, self.image, self.object_pose, self.tactile, self.time = [], [], [], [], []
        self.commands: list[np.ndarray] = []

    def __call__(self, env) -> None:
        if self.env is None:
            self.env = env
            self.points, self.body = env.task.target_points(env.info)
            self.camera = camera_world_pose(env.model, env.data)
            self.human = env.embodiment_name == "mano"
        if env.command is not None:  # the command that led to this moment, from the state before it
            self.commands.append(env.command)
        self.native.append(env.hand.read_native(env.data))
        self.image.append(self.images(env))
        self.object_pose.append(env.object_pose(self.body))
        self.time.append(float(env.data.time))
        if self.human and self.settings.labels == "glove":
            if self._tips is None or self._tips[0] is not env.model:
                self._tips = (env.model, fingertip_geoms(env.model))
            self.tactile.append(fingertip_forces(env.model, env.data, self._tips[1]))

    def finish(self, record: dict) -> dict:
        out = {"frames": len(self.native)}
        if not self.native or not (record["status"] == "success" or self.settings.keep_failures):
            return out
        arrays = self.arrays(record)
        folder = Path(self.settings.staging) / ("" if record["status"] == "success" else FAILURES)
        name = file_name(self.trial.spec.task, self.trial.number)
        write_npz(folder / name, arrays, compressed=True)
        out["file"] = name if record["status"] == "success" else f"{FAILURES}/{name}"
        if "valid" in arrays:
            out["invalid_frames"] = int((~arrays["valid"]).sum())
        return out

    def arrays(self, record: dict) -> dict[str, np.ndarray]:
        """The episode's .npz arrays (docs/advdex-eval.md, "Demonstrations")."""
        env, spec, native = self.env, self.trial.spec, np.stack(self.native)
        out: dict[str, np.ndarray] = {}
        if self.human:
            labels = {"transl": native[:, 0:3], "global_orient": native[:, 3:6], "hand_pose": native[:, 6:51]}
            if self.settings.labels == "video":
                from advdex_eval.labels import video_labels

                rng = np.random.default_rng([int(spec.seed), DEMO_STREAM, 1])
                labels = video_labels(**labels, fps=self.fps, rng=rng)
            out |= {k: (v if k == "valid" else v.astype(np.float32)) for k, v in labels.items()}
        else:
            out["qpos"] = native.astype(np.float32)
            if self.commands:  # action[t] = the command given at frame t; the last frame repeats the one before
                commands = np.stack([*self.commands, self.commands[-1]])
                out["action"] = commands.astype(np.float32)
        out |= {
            "side": np.array("right"),
            "fps": np.array(self.fps),
            "images": np.stack(self.image).astype(np.uint8),
            "instruction": np.array(env.instruction),
            "task": np.array(spec.task),
            "domain": np.array(self.settings.domain),
            "object_points": np.asarray(self.points, np.float32),
            "object_pose": np.stack(self.object_pose).astype(np.float32),
        }
        if self.tactile:
            out["tactile"] = np.stack(self.tactile).astype(np.float32)
        out |= {
            "time": np.asarray(self.time, np.float64),
            "camera_pose": self.camera.astype(np.float32),
            "object_body": np.array(self.body),
            "variant": np.array(spec.variant),
            "episode": np.array(self.trial.number),
            "region": np.array(int(spec.region)),
            "episode_seed": np.array(int(spec.seed), np.int64),
            "run_seed": np.array(int(self.settings.seed), np.int64),
            "success": np.array(record["status"] == "success"),
        }
        return out

    def close(self) -> None:
        self.images.close()


def video_env(task: str, **kwargs):
    """TaskEnv with the camera jittered per episode (``--labels video``)."""
    from advdex_eval.env import TaskEnv
    from advdex_eval.labels import VIDEO_NOISE

    return TaskEnv(task, camera_jitter=VIDEO_NOISE.camera_jitter, **kwargs)
