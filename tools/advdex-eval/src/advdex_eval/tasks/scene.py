"""The scene of a task: table, lights, camera "main", the appearance of each variant, and the hand at its home
pose; the build's choices stored in the model for reset (docs/tasks.md)."""

from __future__ import annotations

import json
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.embodiments import get_embodiment
from advdex_common.embodiments.base import wrist_to_jaas
from advdex_common.errors import InputError
from advdex_eval.sim import EMBODIMENTS, HandModel, hand_options, hand_spec
from advdex_eval.sim.render import set_quality
from advdex_eval.tasks.geometry import FRICTION, GEOM_TYPES, STATIC, Thing, add_thing
from advdex_eval.tasks.regions import TABLE

HAND_PREFIX = "right/"
META = "advdex_task"  # the custom text that carries the build's choices to reset
HOME_KEY = "home"
VARIANTS = ("default", "unseen_objects", "unseen_env", "omnishare_unseen", "hoi4d")
ENV_VARIANTS = ("default", "unseen_env", "hoi4d")  # the variants that change the environment only
FLOOR_Z = -0.75
# The floor resists rolling (condim 6; MuJoCo's rolling friction is a length: the lever of the resisting torque),
# as a lab floor does: without it a ball or a can knocked off the table rolled on for 4-17 m across the infinite
# plane in the rest of a trial; with 2 mm (a 7 cm ball's rolling coefficient about 0.06, a carpet's) it stops within
# about a metre. The table keeps condim 3: rolling friction on every object's table contacts cost 2-3 times the
# physics step.
FLOOR_ROLLING = 0.002
# Home: the canonical wrist (MANO J0) 12 cm behind the workspace, 22 cm up, palm down, fingers along +x (canonical
# -X), thumb side +y (canonical +Z); the same JAAS wrist pose for every embodiment.
HOME_ROTATION = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
HOME_POSITION = np.array([-0.12, 0.0, 0.22])
SETTLE_S = 0.3  # reset lets the placed objects settle this long (hand held at home), then sets time to 0
CAMERA_POS, CAMERA_TARGET, CAMERA_FOVY = np.array([0.68, 0.0, 0.52]), np.array([0.14, 0.0, 0.04]), 50.0


@dataclass(frozen=True)
class Look:
    """An environment's appearance: table texture (builtin, two colours, repeats), the key light, the camera's
    offset from its nominal pose (dx, dy, dz metres; dyaw, dpitch degrees), how many distractor objects, and the
    human hand's possible skin tones (sim.SKIN_TONES indices)."""

    table: tuple[tuple[float, float, float], tuple[float, float, float]]
    texture: str
    texrepeat: tuple[float, float]
    light_dir: tuple[float, float, float]
    light_diffuse: tuple[float, float, float]
    ambient: tuple[float, float, float]
    camera_shift: tuple[float, float, float, float, float] = (0.0, 0.0, 0.0, 0.0, 0.0)
    distractors: int = 0
    skin_tones: tuple[int, ...] = (0,)


LOOKS = {
    "default": Look(
        ((0.62, 0.48, 0.34), (0.57, 0.44, 0.31)), "checker", (6, 5), (0.2, 0.1, -1.0), (0.75,) * 3, (0.3,) * 3
    ),
    "unseen_env": Look(
        ((0.22, 0.28, 0.36), (0.32, 0.38, 0.46)),
        "checker",
        (14, 12),
        (-0.5, 0.4, -0.8),
        (0.85, 0.80, 0.65),
        (0.22, 0.22, 0.26),
        camera_shift=(0.03, -0.04, 0.02, 4.0, -3.0),
        distractors=2,
    ),
    "hoi4d": Look(
        ((0.86, 0.86, 0.84), (0.55, 0.56, 0.58)),
        "gradient",
        (1, 1),
        (0.5, -0.3, -0.9),
        (0.95, 0.88, 0.78),
        (0.35, 0.33, 0.30),
        camera_shift=(-0.04, 0.05, 0.04, -5.0, 4.0),
        distractors=2,
        skin_tones=(1, 2, 3),
    ),
}
LOOKS["unseen_objects"] = LOOKS["omnishare_unseen"] = LOOKS["default"]


def camera_pose(shift: tuple[float, float, float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Position and quaternion of camera "main": at CAMERA_POS looking at CAMERA_TARGET, then shifted by
    (dx, dy, dz) and turned by (dyaw, dpitch) degrees. MuJoCo cameras look along their -z with +y up."""
    forward = CAMERA_TARGET - CAMERA_POS
    yaw = np.arctan2(forward[1], forward[0]) + np.radians(shift[3])
    pitch = np.arctan2(forward[2], np.linalg.norm(forward[:2])) + np.radians(shift[4])
    forward = np.array([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    quat = Rotation.from_matrix(np.column_stack([right, up, -forward])).as_quat(scalar_first=True)
    return CAMERA_POS + shift[:3], quat


def home_native(embodiment: str) -> np.ndarray:
    """The embodiment's native vector at the home pose: HOME wrist, fingers at their JAAS rest (open)."""
    emb = get_embodiment(embodiment)
    hand = np.zeros(jaas.HAND_DIM)
    hand[jaas.WRIST] = wrist_to_jaas(HOME_ROTATION, HOME_POSITION)
    native, _ = emb.hand_from_jaas(np.where(emb.hand_mask("right"), hand, 0.0), "right")
    return np.asarray(native, np.float64)


class Scene:
    """A task's MjSpec while it is built: table, floor, lights and camera "main" of the variant's look; the
    task adds its objects (``add``) and records its choices in ``meta``; ``finish`` attaches the hand and stores
    the home keyframe."""

    def __init__(self, task: str, variant: str, image_size: int, rng: np.random.Generator):
        self.look, self.rng = LOOKS[variant], rng
        self.meta: dict = {"task": task, "variant": variant, "things": {}, "distractors": []}
        self.spec = spec = mujoco.MjSpec()
        spec.modelname = task
        hand_options(spec)
        spec.visual.global_.offwidth = spec.visual.global_.offheight = image_size
        set_quality(spec.visual.quality)
        spec.visual.headlight.ambient = self.look.ambient
        spec.visual.headlight.diffuse = (0.25, 0.25, 0.25)
        builtin = {"checker": mujoco.mjtBuiltin.mjBUILTIN_CHECKER, "gradient": mujoco.mjtBuiltin.mjBUILTIN_GRADIENT}
        spec.add_texture(
            name="table",
            type=mujoco.mjtTexture.mjTEXTURE_2D,
            builtin=builtin[self.look.texture],
            rgb1=self.look.table[0],
            rgb2=self.look.table[1],
            width=256,
            height=256,
        )
        material = spec.add_material(name="table", texrepeat=self.look.texrepeat, specular=0.1)
        material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "table"
        world = spec.worldbody
        lo, hi = TABLE
        table = world.add_geom(name="table", type=GEOM_TYPES["box"], material="table", friction=FRICTION)
        table.size, table.pos = [*(hi - lo) / 2, 0.02], [*(hi + lo) / 2, -0.02]
        floor = world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2, 2, 0.1], rgba=[0.3] * 3 + [1])
        floor.pos = [0, 0, FLOOR_Z]
        floor.condim, floor.friction = 6, [*FRICTION[:2], FLOOR_ROLLING]
        for geom in (table, floor):
            geom.contype, geom.conaffinity = STATIC
        direction = np.asarray(self.look.light_dir) / np.linalg.norm(self.look.light_dir)
        world.add_light(
            name="key",
            type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
            pos=-direction * 1.5,
            dir=direction,
            diffuse=self.look.light_diffuse,
            specular=(0.2, 0.2, 0.2),
            castshadow=True,
        )
        pos, quat = camera_pose(self.look.camera_shift)
        world.add_camera(name="main", pos=pos, quat=quat, fovy=CAMERA_FOVY)

    def add(self, thing: Thing, name: str | None = None, **kwargs) -> mujoco.MjsBody:
        """Add a catalogue thing as body ``name`` (default: its key; see add_thing) and remember which it is."""
        name = name or thing.key
        self.meta["things"][name] = thing.key
        return add_thing(self.spec, thing, name, **kwargs)

    def finish(self, embodiment: str) -> mujoco.MjSpec:
        """The hand under HAND_PREFIX (skin tone drawn from the look, for every embodiment alike), the meta text,
        and the keyframe "home": hand at home_native, everything else at its default pose."""
        if embodiment not in EMBODIMENTS:
            raise InputError(f"unknown embodiment {embodiment!r}; expected one of {', '.join(EMBODIMENTS)}")
        tones = self.look.skin_tones
        tone = int(tones[int(self.rng.random() * len(tones))])  # one draw whatever the look
        hand = hand_spec(embodiment, "right", tone if embodiment == "mano" else 0)
        self.spec.attach(hand, prefix=HAND_PREFIX, frame=self.spec.worldbody.add_frame())
        self.meta["skin_tone"] = tone if embodiment == "mano" else None
        self.spec.add_text(name=META, data=json.dumps(self.meta))
        model = self.spec.compile()
        data = mujoco.MjData(model)
        HandModel(model, embodiment, "right", HAND_PREFIX).set_native(data, home_native(embodiment))
        self.spec.add_key(
            name=HOME_KEY, qpos=data.qpos, mpos=data.mocap_pos.ravel(), mquat=data.mocap_quat.ravel(), ctrl=data.ctrl
        )
        return self.spec


def read_meta(model: mujoco.MjModel) -> dict:
    """The build's choices (Scene.meta) stored in the model."""
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TEXT, META)
    if index < 0:
        raise InputError(f"the model has no text {META!r}: it was not built by a task")
    start = model.text_adr[index]
    return json.loads(bytes(model.text_data[start : start + model.text_size[index] - 1]).decode())
