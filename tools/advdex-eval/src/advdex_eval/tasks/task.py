"""The Task base class: build (scene + objects of a variant) -> reset (seeded placement in a region) ->
instruction -> success from the simulator state (docs/tasks.md)."""

from __future__ import annotations

import mujoco
import numpy as np

from advdex_common.errors import InputError
from advdex_eval.tasks.geometry import Thing, yaw_quat
from advdex_eval.tasks.objects import CATALOGUE, DISTRACTORS
from advdex_eval.tasks.regions import N_REGIONS, WORKSPACE, Layout
from advdex_eval.tasks.scene import ENV_VARIANTS, HOME_KEY, SETTLE_S, Scene, read_meta
from advdex_eval.tasks.state import set_pose


class Task:
    """One task. Subclasses set ``name``, ``time_limit_s``, ``instruction_template`` (formatted with the reset's
    info), ``variants``, and fill ``populate`` (add objects to the scene), ``place`` (put them in a region) and
    ``success``; a task whose success depends on the past also fills ``update`` (its record in info["monitor"])."""

    name: str
    time_limit_s: float
    instruction_template: str
    variants: tuple[str, ...] = ENV_VARIANTS

    def check_variant(self, variant: str) -> None:
        if variant not in self.variants:
            raise InputError(f"task {self.name!r} has no variant {variant!r}; expected one of {self.variants}")

    def build(self, embodiment: str, variant: str, image_size: int, rng: np.random.Generator) -> mujoco.MjSpec:
        """The scene: table, lights, camera "main" (offscreen buffer ``image_size`` square), the task's objects
        (drawn from ``rng`` where the variant has a set), the look's distractors, and the hand under "right/" at
        the keyframe "home". Draws from ``rng`` alike for every embodiment, so a seed means the same objects."""
        self.check_variant(variant)
        if image_size < 1:
            raise InputError(f"image_size must be positive, got {image_size}")
        scene = Scene(self.name, variant, image_size, rng)
        self.populate(scene, variant, rng)
        # the same draws whatever the look, so that variants differing only in look place the objects alike
        for k in rng.permutation(len(DISTRACTORS))[: scene.look.distractors]:
            scene.add(DISTRACTORS[k])
            scene.meta["distractors"].append(DISTRACTORS[k].key)
        return scene.finish(embodiment)

    def reset(self, model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator, region: int) -> dict:
        """Reset to the keyframe "home", place the task's objects for ``region`` (0..3), then the distractors
        anywhere free in the workspace; let everything settle SETTLE_S with the hand held at home; set the time to
        0. Returns the privileged info (JSON-able; see docs/tasks.md)."""
        if region not in range(N_REGIONS):
            raise InputError(f"region must be in 0..{N_REGIONS - 1}, got {region}")
        mujoco.mj_resetDataKeyframe(model, data, mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, HOME_KEY))
        meta = read_meta(model)
        layout = Layout(rng)
        info = {"task": self.name, "variant": meta["variant"], "region": int(region)}
        info |= self.place(model, data, rng, layout, int(region), meta)
        for name in meta["distractors"]:
            thing = CATALOGUE[meta["things"][name]]
            xy = layout.sample(*WORKSPACE, thing.radius)
            set_pose(model, data, name, [*xy, thing.rest_z], yaw_quat(rng.uniform(-np.pi, np.pi)))
        info["distractors"] = meta["distractors"]
        mujoco.mj_forward(model, data)
        mujoco.mj_step(model, data, nstep=round(SETTLE_S / model.opt.timestep))
        data.time = 0.0
        mujoco.mj_forward(model, data)
        info["monitor"] = {}
        return info

    def instruction(self, info: dict) -> str:
        return self.instruction_template.format(**info)

    def target_points(self, info: dict) -> tuple[np.ndarray, str]:
        """(N_POINTS, 3) float32 surface points of the target object in its body frame, and that body's name."""
        return CATALOGUE[info["target_object"]].points, info["target"]

    def update(self, model: mujoco.MjModel, data: mujoco.MjData, info: dict) -> None:
        """Called after every control step (TaskEnv.step)."""

    # ---- what a task fills in

    def populate(self, scene: Scene, variant: str, rng: np.random.Generator) -> None:
        raise NotImplementedError

    def place(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        rng: np.random.Generator,
        layout: Layout,
        region: int,
        meta: dict,
    ) -> dict:
        raise NotImplementedError

    def success(self, model: mujoco.MjModel, data: mujoco.MjData, info: dict) -> tuple[bool, str | None]:
        raise NotImplementedError

    # ---- shared by the tasks

    @staticmethod
    def put(model, data, rng, layout: Layout, name: str, thing: Thing, region: int) -> list[float]:
        """Place a free object resting upright in ``region`` with a random yaw; returns its position."""
        xy = layout.in_region(region, thing.radius)
        position = [*map(float, xy), thing.rest_z]
        set_pose(model, data, name, position, yaw_quat(rng.uniform(-np.pi, np.pi)))
        return position

    @staticmethod
    def fix(model, data, layout: Layout, name: str, thing: Thing, region: int) -> list[float]:
        """Place a fixture (unrotated) near the centre of ``region``; returns its position."""
        position = [*map(float, layout.near_centre(region, thing.half_xy)), 0.0]
        set_pose(model, data, name, position)
        return position
