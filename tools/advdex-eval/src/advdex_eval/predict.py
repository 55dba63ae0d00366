"""``advdex-eval predict``: a checkpoint's action chunks at every K-th frame of every episode of a JAAS store,
written as a prediction store for ``hand-metrics``. See docs/advdex-eval.md "predict" (the store's contract too).

Sample m is frame t of episode e (t = 0, K, 2K, ... < T): the observation is that frame's image, JAAS state and
mask and the episode's instruction; ``pred[m]`` is the first chunk the policy samples there (its first
``--horizon`` rows), ``gt[m]`` the store's actions of frames t .. t+H-1 (the window of
``WindowDataset``: the commands where recorded, else the frames t+1 .. t+H; the last frame's repeated past the
episode's end), ``mask[m]`` the ground truth's mask, False on those repeated rows and on slots the checkpoint does
not predict. The sampler's noise is seeded per sample from (seed, episode, frame), so a
sample's prediction does not depend on the batch size, on ``--every`` or on the other samples.

The model calls go through ``CheckpointPolicy.act_batch``, the batched form of what ``trials`` calls per step;
the next batch's images are read (and its noise drawn) in a thread while the model runs.
"""

from __future__ import annotations

import contextlib
import json
import os
import time
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from advdex_common.cli import emit, note, paths_from_args_or_stdin, progress
from advdex_common.errors import InputError
from advdex_common.files import exists_error
from advdex_common.rotations import quat_to_matrix

DEFAULT_BATCH = 64
PRED_SUFFIX = ".pred.zarr"


def sample_frames(episode_ends: np.ndarray, every: int) -> tuple[np.ndarray, np.ndarray]:
    """(episode, frame within the episode) of every ``every``-th frame of every episode, frame 0 first."""
    if not isinstance(every, int | np.integer) or every < 1:
        raise InputError(f"--every must be a positive integer, got {every!r}")
    lengths = np.diff(np.concatenate([[0], np.asarray(episode_ends, np.int64)]))
    frames = [np.arange(0, n, every, dtype=np.int64) for n in lengths]
    episodes = np.repeat(np.arange(len(lengths), dtype=np.int64), [len(f) for f in frames])
    return episodes, np.concatenate(frames) if frames else np.zeros(0, np.int64)


def sample_noise(seed: int, episode: int, frame: int, shape: tuple[int, ...]):
    """The sampler's starting noise of one sample: standard normal, a function of (seed, episode, frame) only."""
    import torch

    state = np.random.SeedSequence([int(seed), int(episode), int(frame)]).generate_state(2, np.uint64)
    generator = torch.Generator().manual_seed(int(state[0] >> np.uint64(1)))
    return torch.randn(shape, generator=generator)


def object_points_at(points: np.ndarray, pose: np.ndarray | None) -> np.ndarray:
    """Object points (M, P, 3) in the store's frame: ``points`` in the object's frame moved by ``pose`` (M, 7)
    = position + quaternion w-first, or, without poses, as they are (the store frame at the episode's start)."""
    if pose is None:
        return points.astype(np.float32, copy=False)
    rotation = quat_to_matrix(pose[:, 3:].astype(np.float64))  # (M, 3, 3)
    moved = np.einsum("mij,mpj->mpi", rotation, points.astype(np.float64)) + pose[:, None, :3]
    return moved.astype(np.float32)


def default_out(store_url: str) -> str:
    """``<stem>.pred.zarr`` beside a local store (``demos.jaas.zarr`` -> ``demos.pred.zarr``); for a remote URL,
    in the working directory."""
    url = store_url.rstrip("/")
    local = "://" not in url or url.startswith("file://")
    path = Path(url.removeprefix("file://"))
    name = path.name
    for suffix in (".zip", ".zarr", ".jaas"):
        name = name.removesuffix(suffix)
    name = (name or "predictions") + PRED_SUFFIX
    return str(path.with_name(name)) if local else name


def _absolute(url: str) -> str:
    return url if "://" in url else os.path.abspath(url)


@contextlib.contextmanager
def torch_threads(threads: int | None) -> Iterator[int]:
    """torch's intra-op thread count set to ``threads`` (None: left as it is) inside; yields the count in use."""
    import torch

    previous = torch.get_num_threads()
    if threads is not None:
        torch.set_num_threads(int(threads))
    try:
        yield torch.get_num_threads()
    finally:
        torch.set_num_threads(previous)


class _Samples:
    """The samples of a store and what each batch of them needs: observations, ground truth windows, noise."""

    def __init__(self, store, every: int, horizon: int, model_horizon: int, seed: int, history: int = 1):
        from advdex_common.store import WindowDataset

        self.store, self.seed, self.noise_shape = store, seed, (model_horizon, 108)
        self.episodes, self.frames = sample_frames(store.episode_ends, every)
        starts = np.concatenate([[0], store.episode_ends[:-1]]).astype(np.int64)
        self.rows = starts[self.episodes] + self.frames
        self.windows = WindowDataset(store, horizon=horizon, images=False, history=history)
        self.points = store.arrays.object_points[:] if store.has_object_points else None
        self.pose = store.load("object_pose") if store.has_object_pose else None

    def __len__(self) -> int:
        return len(self.rows)

    def read(self, part: slice) -> dict:
        """One batch (run in the read-ahead thread)."""
        pairs = list(zip(self.episodes[part].tolist(), self.frames[part].tolist(), strict=True))
        items = [self.windows.window(e, t) for e, t in pairs]
        keys = ("state", "state_mask", "history", "history_mask", "action", "action_mask")
        batch = {key: np.stack([i[key] for i in items]) for key in keys}
        batch["truth"] = batch.pop("action_mask") & ~np.stack([i["is_pad"] for i in items])[..., None]
        batch["instruction"] = [i["instruction"] for i in items]
        batch["image"] = self.store.arrays.image.oindex[self.rows[part]]
        batch["noise"] = np.stack([sample_noise(self.seed, e, t, self.noise_shape).numpy() for e, t in pairs])
        if self.points is not None:
            pose = None if self.pose is None else self.pose[self.rows[part]]
            batch["object_points"] = object_points_at(self.points[self.episodes[part]], pose)
        return batch


def predict_store(
    ckpt: str,
    store_url: str,
    out: str | None = None,
    *,
    every: int = 1,
    horizon: int | None = None,
    batch_size: int = DEFAULT_BATCH,
    seed: int = 0,
    device: str = "auto",
    threads: int | None = None,
    overwrite: bool = False,
    quiet: bool = True,
) -> dict:
    """Predict with checkpoint ``ckpt`` at every ``every``-th frame of every episode of ``store_url`` and write
    the prediction store ``out`` (default: ``default_out(store_url)``) atomically. Returns a summary dict
    (``out``, ``n_samples``, ``horizon``, ``samples_per_s``, ...). ``threads``: torch's intra-op threads while it
    runs (default: torch's own, one per core). Bad input is an InputError, raised before any model call."""
    from advdex_common.predictions import write_predictions
    from advdex_common.store import open_store
    from advdex_common.store.location import Location

    for name, value in (("--batch", batch_size), ("--threads", threads), ("--every", every)):
        if value is not None and (not isinstance(value, int | np.integer) or value < 1):
            raise InputError(f"{name} must be a positive integer, got {value!r}")
    out = (out or default_out(store_url)).rstrip("/")
    if Location.parse(out).exists() and not overwrite:
        raise exists_error(out)
    with open_store(store_url) as store:
        if not store.has_images:
            raise InputError(
                f"{store_url}: the store has no data/image; the checkpoint's policy needs one image per "
                "frame (both backbones read the image)"
            )
        from advdex_policy import CheckpointPolicy, load_checkpoint
        from advdex_policy.device import pick_device

        target = pick_device(device)
        policy = CheckpointPolicy(load_checkpoint(ckpt, use_ema=True), seed=seed, device=target)
        h = policy.horizon if horizon is None else horizon
        if not isinstance(h, int | np.integer) or not 1 <= h <= policy.horizon:
            raise InputError(f"--horizon must be in 1..{policy.horizon} (the checkpoint's horizon), got {horizon!r}")
        samples = _Samples(store, every, int(h), policy.horizon, seed, history=policy.history)
        m = len(samples)
        arrays = {
            "pred": np.zeros((m, h, 108), np.float32),
            "gt": np.zeros((m, h, 108), np.float32),
            "mask": np.zeros((m, h, 108), bool),
            "state": np.zeros((m, 108), np.float32),
            "object_points": None if samples.points is None else np.zeros((m, samples.points.shape[1], 3), np.float32),
        }
        note(
            f"{m} samples (every {every} frames of {store.n_episodes} episodes) of {store_url}, horizon {h}, batch "
            f"{batch_size} on {target} -> {out}",
            quiet=quiet,
        )
        parts = [slice(i, min(i + batch_size, m)) for i in range(0, m, batch_size)]
        unpredicted, start = 0, time.perf_counter()
        with torch_threads(threads) as n_threads, ThreadPoolExecutor(max_workers=1) as pool:
            pending = pool.submit(samples.read, parts[0])
            for k, part in enumerate(progress(parts, "predict", quiet=quiet)):
                batch = pending.result()
                if k + 1 < len(parts):
                    pending = pool.submit(samples.read, parts[k + 1])
                chunk, chunk_mask = policy.act_batch(
                    batch["image"],
                    batch["state"],
                    batch["state_mask"],
                    batch["instruction"],
                    noise=batch["noise"],
                    histories=batch["history"] if policy.history > 1 else None,
                    history_masks=batch["history_mask"] if policy.history > 1 else None,
                )
                arrays["pred"][part], arrays["gt"][part] = chunk[:, :h], batch["action"]
                arrays["mask"][part] = batch["truth"] & chunk_mask[:, None]
                arrays["state"][part] = batch["state"]
                if arrays["object_points"] is not None:
                    arrays["object_points"][part] = batch["object_points"]
                unpredicted += int((batch["truth"] & ~chunk_mask[:, None]).sum())
        seconds = time.perf_counter() - start
        if unpredicted:
            note(
                f"{unpredicted} ground-truth slot values are masked in {out}: the checkpoint does not predict those "
                "slots (its training stats never saw them)",
                quiet=quiet,
            )
        source, checkpoint = _absolute(store_url), _absolute(str(ckpt))
        write_predictions(
            out,
            **arrays,
            sample_episode=samples.episodes,
            sample_frame=samples.frames,
            sample_task=[store.tasks[e] for e in samples.episodes],
            sample_domain=[store.domains[e] for e in samples.episodes],
            source_store=source,
            checkpoint=checkpoint,
            overwrite=overwrite,
        )
        n_episodes = store.n_episodes
        # the finger map the store's JAAS was made with (jaas-map records it): the predictions mean the same
        finger_map = store.attrs.get("provenance", {}).get("finger_map")
    return {
        "out": out,
        "source_store": source,
        "checkpoint": checkpoint,
        "finger_map": finger_map,
        "n_samples": m,
        "n_episodes": n_episodes,
        "every": every,
        "horizon": int(h),
        "batch_size": batch_size,
        "seed": seed,
        "device": str(target),
        "threads": n_threads,
        "object_points": arrays["object_points"] is not None,
        "unpredicted_slot_values": unpredicted,
        "predict_s": round(seconds, 3),
        "samples_per_s": round(m / seconds, 2) if seconds > 0 else None,
    }


def predict_command(
    store: Annotated[str | None, typer.Argument(help="JAAS store (path or URL); stdin when omitted or -")] = None,
    ckpt: Annotated[str, typer.Option(help="checkpoint directory of advdex-train (EMA weights), or - (stdin)")] = ...,
    every: Annotated[int, typer.Option(help="predict at frames 0, K, 2K, ... of every episode")] = 1,
    horizon: Annotated[int | None, typer.Option(help="keep the first N steps of each chunk [the checkpoint's]")] = None,
    out: Annotated[str | None, typer.Option(help="prediction store [<store stem>.pred.zarr beside the store]")] = None,
    batch_size: Annotated[int, typer.Option("--batch", help="samples per model call")] = DEFAULT_BATCH,
    seed: Annotated[int, typer.Option(help="seed of the sampler's noise (per sample: seed, episode, frame)")] = 0,
    device: Annotated[str, typer.Option(help="auto | cpu | cuda | cuda:N")] = "auto",
    threads: Annotated[
        int | None, typer.Option(help="torch threads [one per core]; 1 is faster when other jobs share the CPU")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print a JSON summary instead of the path")] = False,
    overwrite: Annotated[bool, typer.Option(help="replace an existing --out")] = False,
    quiet: Annotated[bool, typer.Option(help="no progress on stderr")] = False,
) -> None:
    """Predict a checkpoint's first chunk at every K-th frame of a store; write a prediction store for
    hand-metrics (its path goes to stdout)."""
    if ckpt == "-":
        if store in (None, "-"):
            raise InputError("--ckpt - reads the checkpoint from stdin, so give STORE as an argument")
        lines = paths_from_args_or_stdin(["-"])
        if len(lines) != 1:
            raise InputError(f"--ckpt -: expected one checkpoint directory on stdin, got {len(lines)} lines")
        ckpt = lines[0]
        stores = [store]
    else:
        stores = paths_from_args_or_stdin([store] if store else None)
    if len(stores) != 1:
        raise InputError(f"expected one store, got {len(stores)}: {', '.join(stores[:3])}")
    summary = predict_store(
        ckpt,
        stores[0],
        out,
        every=every,
        horizon=horizon,
        batch_size=batch_size,
        seed=seed,
        device=device,
        threads=threads,
        overwrite=overwrite,
        quiet=quiet,
    )
    note(
        f"{summary['n_samples']} samples in {summary['predict_s']} s ({summary['samples_per_s']} samples/s)",
        quiet=quiet,
    )
    if as_json:
        print(json.dumps(summary), flush=True)
    else:
        emit(summary["out"])
