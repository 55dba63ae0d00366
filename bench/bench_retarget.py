"""Speed of the fingertip mapping (docs/embodiments.md, "One meaning of JAAS"), on one thread:

- ``episode``: a human demonstration's JAAS hand poses -> DexH13 joints, 200 frames, in one call (target <= 0.5 s);
- ``step``: the same frames in chunks of ``--replan`` (8) as ``trials`` and ``replay`` execute them, per control
  step (target <= 2 ms);
- ``to_jaas``: DexH13 joints -> JAAS (the canonical hand's pose), 200 frames of the DexH13's own demonstrations.

The frames are the first episodes of ``advdex-eval demos`` (human hand and DexH13, grasp_single) through
``jaas-map``, made under ``--work`` when missing. Prints one JSON line per measurement: the median of
``--repeats`` runs, and the frames the hand could not reach.

    uv run python bench/bench_retarget.py [--work bench/out/retarget] [--repeats 3] [--replan 8]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np

FRAMES = 200


def store(work: Path, embodiment: str) -> Path:
    path = work / f"grasp_single-{embodiment}.jaas.zarr"
    if not path.exists():
        subprocess.run(
            f"advdex-eval demos --embodiment {embodiment} --task grasp_single -n 3 --image-size 16 --workers 1 "
            f"--out {work / f'demos-{embodiment}'} --overwrite --quiet | jaas-map --from {embodiment} --out {path} "
            "--overwrite --quiet",
            shell=True,
            check=True,
        )
    return path


def frames(path: Path, column: str) -> np.ndarray:
    from advdex_common.store import open_store

    data = open_store(str(path)).load(column)
    return np.resize(np.asarray(data, np.float64), (FRAMES, data.shape[1]))  # repeated to 200 if shorter


def timed(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--work", type=Path, default=Path("bench/out/retarget"))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--replan", type=int, default=8)
    args = parser.parse_args()
    args.work.mkdir(parents=True, exist_ok=True)
    os.environ.setdefault("MUJOCO_GL", "egl")
    import torch

    from advdex_common import jaas
    from advdex_retarget import UNREACHABLE, mapped_embodiment

    torch.set_num_threads(1)
    hand = mapped_embodiment("dexh13", "fingertips")
    human = frames(store(args.work, "mano"), "jaas")[:, jaas.hand_slice("right")]
    native = frames(store(args.work, "dexh13"), "native")[:, : hand.native_dim]

    def unreachable() -> int:
        return hand.hand_from_jaas(human, "right")[1].summary().get(UNREACHABLE, {}).get("frames", 0)

    chunks = [human[k : k + args.replan] for k in range(0, FRAMES, args.replan)]
    episode = timed(lambda: hand.hand_from_jaas(human, "right"), args.repeats)
    step = timed(lambda: [hand.hand_from_jaas(c, "right") for c in chunks], args.repeats) / FRAMES
    to_jaas = timed(lambda: hand.hand_to_jaas(native, "right"), args.repeats)
    common = {"frames": FRAMES, "repeats": args.repeats}
    print(
        json.dumps(
            {
                "bench": "retarget_episode",
                "s": round(episode, 4),
                "target_s": 0.5,
                "unreachable": unreachable(),
                **common,
            }
        )
    )
    print(
        json.dumps(
            {"bench": "retarget_step", "ms": round(step * 1e3, 3), "target_ms": 2.0, "replan": args.replan, **common}
        )
    )
    print(json.dumps({"bench": "retarget_to_jaas", "s": round(to_jaas, 4), **common}))


if __name__ == "__main__":
    main()
