"""TaskEnv: one task's scene with one embodiment's right hand, reset from a TrialSpec and stepped at the control
rate, with the camera image and the hand's JAAS state as observations (docs/tasks.md).

Rendering is offscreen; MUJOCO_GL defaults to egl here when this module is the first to import mujoco (MuJoCo
picks its GL backend on import).
"""

# ruff: noqa: E402 (MUJOCO_GL must be set before mujoco is imported)

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco
import numpy as np

from advdex_common.errors import InputError
from advdex_eval.object_speed import ObjectSpeed
from advdex_eval.sim import EMBODIMENTS, PHYSICS_HZ, HandModel, substeps
from advdex_eval.sim.grasp_margin import GraspMargin
from advdex_eval.sim.render import OffscreenRenderer
from advdex_eval.tasks import TrialSpec, get_task, protocol
from advdex_eval.tasks.scene import HAND_PREFIX, LOOKS, camera_pose
from advdex_eval.tasks.state import pose
from advdex_retarget import mapped_embodiment, mapping_for

CAMERA_JITTER_STREAM = 0x43414D  # "CAM": the jitter's own random stream, so the scene's draws do not change


class Observation(Mapping):
    """One observation of TaskEnv (a read-only mapping of its keys). The JAAS ``state`` and ``state_mask`` are
    converted from the hand's native vector of that moment when first read: a policy with privileged state
    (``scripted``) reads them once a block, and the conversion cost a tenth of a millisecond or more a step."""

    KEYS = ("image", "state", "state_mask", "native", "instruction", "time")

    def __init__(self, embodiment, hand: np.ndarray, **entries):
        self._embodiment, self._hand, self._entries = embodiment, hand, entries

    def __getitem__(self, key: str):
        if key in ("state", "state_mask") and key not in self._entries:
            pair = np.concatenate([self._hand, np.zeros_like(self._hand)])
            self._entries["state"], self._entries["state_mask"] = self._embodiment.to_jaas(pair, hands=("right",))
        return self._entries[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self.KEYS)

    def __len__(self) -> int:
        return len(self.KEYS)


class TaskEnv:
    """``task`` with the right hand of ``embodiment`` ("mano" = human, "dexh13", "gripper") in ``variant``.

    Each ``reset(spec)`` rebuilds the scene from the spec's seed (objects and appearance may differ per trial) and
    recompiles only when the scene differs from the last one. ``step(native)`` commands the hand (one native
    vector of the embodiment: the wrist pose and joint targets), runs physics_hz / control_hz physics steps and
    renders camera "main" (``image_size`` square; no image when ``render`` is False). Attributes after a reset:
    ``model``, ``data``, ``hand`` (HandModel), ``info`` (the reset's privileged dict), ``instruction``, ``spec``,
    ``camera_shift`` (the camera's offset from its nominal pose: dx, dy, dz m, dyaw, dpitch degrees), ``clipping``
    (the last step's ``sim.limits.Clipping``: how far its command asked past the arm's and fingers' limits),
    ``object_speed`` (``advdex_eval.object_speed.ObjectSpeed``: the objects' largest speed beyond falling since the
    reset, sampled at every target update).

    ``camera_jitter=(position_sd_m, angle_sd_deg)`` moves camera "main" at every reset by a draw from the spec's
    seed (its own stream: the scene is the same as without): dx, dy, dz ~ N(0, position_sd), dyaw, dpitch ~ N(0,
    angle_sd), each clipped to 2 sd, on top of the variant's shift (simulated demonstrations "from video").

    ``grasp_margin`` (JAAS radians, 0: none) closes the flexion targets of a finger that touches an object past
    the command by that much (``sim.grasp_margin``; for commands that are observed states); ``command`` stays
    the command given.

    ``mapping`` (fingertips | slots; None: the embodiment's default, advdex_retarget) is how JAAS vectors map to
    the hand and back: ``embodiment`` converts them (docs/embodiments.md, "One meaning of JAAS")."""

    def __init__(
        self,
        task: str,
        embodiment: str = "dexh13",
        variant: str = "default",
        image_size: int = 96,
        control_hz: float = 10.0,
        physics_hz: float = PHYSICS_HZ,
        render: bool = True,
        shadows: bool = False,
        camera_jitter: tuple[float, float] | None = None,
        grasp_margin: float = 0.0,
        mapping: str | None = None,
    ):
        self.task = get_task(task)
        self.task.check_variant(variant)
        if embodiment not in EMBODIMENTS:
            raise InputError(f"unknown embodiment {embodiment!r}; expected one of {', '.join(EMBODIMENTS)}")
        if control_hz <= 0 or physics_hz <= 0:
            raise InputError(f"control_hz and physics_hz must be positive, got {control_hz} and {physics_hz}")
        steps = substeps(control_hz, physics_hz)
        if steps is None:
            raise InputError(f"physics_hz / control_hz must be a whole number >= 1, got {physics_hz} / {control_hz}")
        self.embodiment_name, self.variant, self.image_size = embodiment, variant, int(image_size)
        self.mapping = mapping_for(embodiment, mapping)
        self.embodiment = mapped_embodiment(embodiment, self.mapping)
        self.substeps, self.timestep = steps, 1.0 / physics_hz
        self.rendering, self.shadows = render, shadows
        if camera_jitter is not None and (len(camera_jitter) != 2 or min(camera_jitter) < 0):
            raise InputError(f"camera_jitter must be (position_sd_m, angle_sd_deg) >= 0, got {camera_jitter}")
        self.camera_jitter = camera_jitter
        if not (np.isfinite(grasp_margin) and grasp_margin >= 0):
            raise InputError(f"the grasp margin must be a finite number >= 0 (radians), got {grasp_margin!r}")
        self.grasp_margin = float(grasp_margin)
        self.time_limit_s = self.task.time_limit_s
        self._xml: str | None = None
        self._renderer: OffscreenRenderer | None = None
        self.reset(protocol(task, 0, variant)[0])

    def reset(self, spec: TrialSpec) -> Observation:
        """Build, place and settle the trial's initial state (the same for the same spec); the observation."""
        if (spec.task, spec.variant) != (self.task.name, self.variant):
            raise InputError(f"trial {spec} is not for this env ({self.task.name!r}, variant {self.variant!r})")
        rng = np.random.default_rng(spec.seed)
        scene = self.task.build(self.embodiment_name, self.variant, self.image_size, rng)
        xml = scene.to_xml()
        if xml != self._xml:
            self.close()
            self.model = scene.compile()
            self.model.opt.timestep = self.timestep
            self.hand = HandModel(self.model, self.embodiment_name, "right", HAND_PREFIX)
            self.margin = GraspMargin(self.model, self.hand, self.grasp_margin) if self.grasp_margin else None
            self.object_speed = ObjectSpeed(self.model, self.hand.root)
            self._xml = xml
        if self.rendering and self._renderer is None:
            self._renderer = OffscreenRenderer(self.model, self.image_size, self.shadows)
        self.data = mujoco.MjData(self.model)
        self.spec, self.clipping = spec, None  # no control step yet
        self.camera_shift = np.asarray(LOOKS[self.variant].camera_shift, np.float64)
        if self.camera_jitter is not None:
            self._jitter_camera(spec.seed)
        self.info = self.task.reset(self.model, self.data, rng, spec.region)
        self.object_speed.reset(self.data)
        self.command: np.ndarray | None = None  # the last native command of step(); none since the reset
        self.instruction = self.task.instruction(self.info)
        return self.observation()

    def _jitter_camera(self, seed: int) -> None:
        position_sd, angle_sd = self.camera_jitter
        scale = np.array([position_sd] * 3 + [angle_sd] * 2)
        draw = np.random.default_rng([int(seed), CAMERA_JITTER_STREAM]).normal(0.0, 1.0, 5).clip(-2.0, 2.0)
        self.camera_shift = self.camera_shift + scale * draw
        camera = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_CAMERA, "main")
        self.model.cam_pos[camera], self.model.cam_quat[camera] = camera_pose(tuple(self.camera_shift))

    def step(self, native, label=None) -> Observation:
        """One control step: drive the hand to ``native`` over the physics steps (the command limited to what the
        arm and the fingers can do, its targets ramped from the last command: HandModel.drive; ``clipping`` is
        the step's Clipping; with a grasp margin, a touching finger's targets closed past it), update the task's
        monitor; the observation. ``label``: the command to record instead of ``native`` when the execution is
        perturbed on purpose (runner.perturb)."""
        # what the hand was told, or what its supervisor meant (demos record it as the action)
        self.command = np.array(native if label is None else label, np.float64)
        self.clipping = self.hand.drive(
            self.model, self.data, native, self.substeps, self.margin, watch=self.object_speed
        )
        self.task.update(self.model, self.data, self.info)
        return self.observation()

    def render(self) -> np.ndarray | None:
        """(S, S, 3) uint8 image of camera "main" now, or None without rendering."""
        if self._renderer is None:
            return None
        self._renderer.update_scene(self.data, camera="main")
        return self._renderer.render()

    def observation(self) -> Observation:
        """image, state (108,) float32 JAAS of the hand read back from the simulator, state_mask (108,) bool,
        native (D,) float32, instruction, time (s)."""
        native = self.hand.read_native(self.data)
        return Observation(
            self.embodiment,
            native,
            image=self.render(),
            native=native.astype(np.float32),
            instruction=self.instruction,
            time=float(self.data.time),
        )

    def success(self) -> tuple[bool, str | None]:
        """The task's success test now, with the reason when it fails."""
        return self.task.success(self.model, self.data, self.info)

    @property
    def done(self) -> bool:
        """Whether the trial's time limit is reached."""
        return self.data.time >= self.time_limit_s - 1e-9

    def object_pose(self, body: str) -> np.ndarray:
        """(7,) world position + quaternion (w-first) of a body, e.g. info["target"]."""
        return pose(self.model, self.data, body)

    def close(self) -> None:
        """Free the renderer (a later reset makes a new one)."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __enter__(self) -> TaskEnv:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
