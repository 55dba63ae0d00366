"""The profiles every target runs at: ``smoke`` (any numbers, in ``make test``), ``small`` (this 2-core CPU) and
``paper`` (the paper's scale, for a GPU). docs/tables.md gives their costs."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from advdex_common.errors import InputError
from advdex_policy.config import TINY


@dataclass(frozen=True)
class Profile:
    """How big a target runs. ``trials`` None: the closed-loop targets wait for the learning issue's recipe."""

    name: str
    demos: int  # simulated demonstrations per pretraining store and per evaluation split
    image_size: int
    steps: int  # pretraining steps of every recipe
    batch: int
    seeds: tuple[int, ...]  # training seeds of Table 1
    every: int  # advdex-eval predict --every: the chunks scored per episode
    policy: dict = field(default_factory=dict)  # --set policy.* on top of the recipes
    train: dict = field(default_factory=dict)  # --set train.*
    bootstrap: int = 1000  # hand-metrics' resamples
    features: int = 512  # windows per store for Figure 4
    robot_demos: int = 2  # DexH13 demonstrations per task for post-training
    posttrain_steps: int = 4
    # trials per task in Tables 2 and 3 and the few-shot figure; None: those targets wait for the learning issue's
    # recipe (its N and budget) instead of printing the numbers of policies that do not grasp yet
    trials: int | None = None
    shots: tuple[int, ...] = (0, 5, 20)
    time_limit: float | None = None  # shortens every trial (smoke only: its numbers mean nothing)

    def sets(self) -> list[str]:
        return [f"--set=policy.{k}={v}" for k, v in self.policy.items()] + [
            f"--set=train.{k}={v}" for k, v in self.train.items()
        ]


PROFILES = {
    "smoke": Profile(
        "smoke",
        demos=2,
        image_size=16,
        steps=4,
        batch=8,
        seeds=(0,),
        every=10,
        policy=TINY,
        train={"warmup": 2, "probe_windows": 32},
        bootstrap=100,
        features=32,
        robot_demos=1,
        posttrain_steps=2,
        trials=1,
        shots=(0, 1),
        time_limit=0.5,
    ),
    "small": Profile(
        "small",
        demos=12,
        image_size=48,
        steps=800,
        batch=32,
        seeds=(0, 1),
        every=4,
        policy={"image_size": 48},
        train={"warmup": 80},
        features=256,
        robot_demos=10,
        posttrain_steps=300,
    ),
    "paper": Profile(
        "paper",
        demos=200,  # the paper's splits hold 200 trajectories each
        image_size=96,
        steps=20000,
        batch=64,
        seeds=(0, 1, 2),
        every=4,
        robot_demos=200,  # 1,000 robot demonstrations over the five seen tasks
        posttrain_steps=20000,
    ),
}


def get_profile(name: str) -> Profile:
    if name not in PROFILES:
        raise InputError(f"unknown profile {name!r}; expected one of {', '.join(PROFILES)}")
    return PROFILES[name]


def with_seeds(profile: Profile, seeds: str | None) -> Profile:
    """The profile with other training seeds (``--seeds 0,1``); the result files record the seeds used."""
    if seeds is None:
        return profile
    try:
        chosen = tuple(int(s) for s in seeds.split(","))
    except ValueError:
        raise InputError(f"--seeds must be whole numbers separated by commas, got {seeds!r}") from None
    if len(set(chosen)) != len(chosen) or min(chosen) < 0:
        raise InputError(f"--seeds must be distinct and non-negative, got {seeds!r}")
    return replace(profile, seeds=chosen)
