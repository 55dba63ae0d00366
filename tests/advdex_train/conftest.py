"""Small synthetic stores and a tiny policy for the advdex-train tests (kept small: the suite runs on 2 cores)."""

import numpy as np
import pytest
from tests.conftest import invoke

from advdex_common.jaas import JAAS_DIM
from advdex_common.store import Episode, write_store
from advdex_policy.config import TINY

TINY_SETS = [f"--set=policy.{k}={v}" for k, v in TINY.items()]
FAST = ["--set=train.warmup=2", "--set=train.probe_windows=32", "--workers", "0"]
COLOURS = {"human_glove": (200, 60, 60), "human_video": (60, 200, 60), "gripper": (60, 60, 200), "dexh13": (90, 90, 90)}


def make_store(path, domain: str, episodes: int = 3, frames: int = 12, image_size: int = 16, seed: int = 0) -> str:
    """A store of ``episodes`` smooth random episodes of one domain, images tinted by the domain."""
    rng = np.random.default_rng(seed)
    mask = np.zeros(JAAS_DIM, bool)
    mask[: 54 if domain.startswith("human") else 11] = True
    out = []
    for _ in range(episodes):
        t = np.linspace(0, 1, frames)[:, None]
        jaas = np.sin(2 * np.pi * (t * rng.uniform(0.5, 1.5, JAAS_DIM) + rng.uniform(0, 1, JAAS_DIM))) * 0.3
        image = np.clip(np.array(COLOURS[domain]) + rng.normal(0, 20, (frames, image_size, image_size, 3)), 0, 255)
        out.append(
            Episode(
                jaas=(jaas * mask).astype(np.float32),
                jaas_mask=np.broadcast_to(mask, (frames, JAAS_DIM)),
                native=np.zeros((frames, 7), np.float32),
                domain=domain,
                task="toy",
                instruction=f"move the {domain} hand",
                image=image.astype(np.uint8),
            )
        )
    return write_store(str(path), out, embodiment=domain, fps=10.0)


@pytest.fixture(scope="session")
def stores(tmp_path_factory) -> dict[str, str]:
    root = tmp_path_factory.mktemp("stores")
    return {d: make_store(root / f"{d}.zarr", d, seed=k) for k, d in enumerate(COLOURS)}


def tiny_args(*stores, steps: int = 4, out, extra=()) -> list[str]:
    return [
        *map(str, stores),
        "--steps",
        str(steps),
        "--batch",
        "8",
        "--out",
        str(out),
        "--quiet",
        *TINY_SETS,
        *FAST,
        *extra,
    ]


@pytest.fixture(scope="session")
def trained(stores, tmp_path_factory) -> str:
    """A checkpoint of recipe ours after 4 steps on three domains."""
    from advdex_train.cli import main

    out = tmp_path_factory.mktemp("runs") / "ours"
    result = invoke(main, *tiny_args(stores["human_glove"], stores["human_video"], stores["gripper"], out=out))
    assert result.code == 0, result.stderr
    return str(out)
