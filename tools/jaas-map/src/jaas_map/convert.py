"""Inputs -> source episodes -> JAAS episodes -> one store."""

from __future__ import annotations

import glob
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from advdex_common.cli import note, progress
from advdex_common.embodiments import MappedHand, get_embodiment
from advdex_common.errors import InputError
from advdex_common.jaas import hand_slice
from advdex_common.store import Episode, StoreWriter
from advdex_retarget import mapped_embodiment, mapping_for
from jaas_map import __version__
from jaas_map.images import resize_images
from jaas_map.readers.lerobot import LeRobotOptions, read_lerobot
from jaas_map.readers.lerobot_dataset import is_lerobot_dir
from jaas_map.readers.mano import read_mano
from jaas_map.readers.native import read_native
from jaas_map.readers.source import SourceEpisode
from jaas_map.readers.vitra import read_vitra
from jaas_map.units import in_metres

DEFAULT_DOMAIN = {"mano": "human", "dexh13": "dexh13", "gripper": "gripper"}
EPISODE_SUFFIX = {"vitra": ".npy"}  # the file each episode is, per source; .npz for the others


@dataclass(frozen=True)
class ConvertOptions:
    source: str  # mano | dexh13 | gripper | hand:FILE | lerobot
    domain: str | None = None
    task: str | None = None
    instruction: str | None = None
    fps: float | None = None
    frame: str = "world"
    mapping: str | None = None  # LeRobot mapping file
    finger_map: str | None = None  # fingertips | slots (advdex_retarget; None: the embodiment's default)
    mano_pose: str = "flat"  # flat | mean
    mano_model: str | None = None  # directory of the user's MANO model files (the subject's J0 from betas)
    overwrite: bool = False
    quiet: bool = False
    scale: float = 1.0  # lengths of the inputs -> metres (0.001 for millimetres)
    image_size: int | None = None  # resize every image to N x N
    camera: str | None = None  # LeRobot: the camera feature that becomes data/image ("none": no images)
    actions: str = "next_state"  # LeRobot: next_state | action (the data set's action column)
    urdf: str | None = None  # LeRobot arm recorded as joint angles: its URDF ...
    ee_link: str | None = None  # ... and the link whose pose is the wrist


def expand_inputs(inputs: list[str], source: str) -> list[str]:
    """Files, directories (their ``*.npz``, or ``*.npy`` for VITRA; a LeRobot data set stays one input) and glob
    patterns, in order."""
    suffix = EPISODE_SUFFIX.get(source, ".npz")
    out: list[str] = []
    for item in inputs:
        path = Path(item)
        if any(c in item for c in "*?["):
            matches = sorted(glob.glob(item, recursive=True))
            if not matches:
                raise InputError(f"{item}: the pattern matches no file")
            out += matches
        elif path.is_dir() and not (source == "lerobot" and is_lerobot_dir(path)):
            found = sorted(str(p) for p in path.glob(f"*{suffix}"))
            if not found:
                raise InputError(f"{item}: the directory holds no {suffix} file")
            out += found
        elif path.exists():
            out.append(item)
        else:
            raise InputError(f"{item}: no such file or directory")
    if not out:
        raise InputError("no input given")
    return out


def default_out(first_input: str) -> str:
    """``<stem>.jaas.zarr`` beside the first input."""
    path = Path(first_input.split("#")[0])
    return str(path.with_name(f"{path.stem if path.is_file() else path.name}.jaas.zarr"))


def read_sources(paths: list[str], options: ConvertOptions):
    """Yield the source episodes of every input, in metres (``units.in_metres``: scaled and range-checked)."""
    for source in _read_native_units(paths, options):
        yield in_metres(source, options.scale)


def _read_native_units(paths: list[str], options: ConvertOptions):
    if options.source == "lerobot":
        if not options.mapping:
            raise InputError("--from lerobot needs --mapping FILE naming which columns are which native joints")
        for path in paths:
            if not is_lerobot_dir(Path(path)):
                raise InputError(f"{path}: not a LeRobot data set directory (no meta/info.json)")
            yield from read_lerobot(
                path,
                LeRobotOptions(
                    mapping=options.mapping,
                    camera=options.camera,
                    actions=options.actions,
                    urdf=options.urdf,
                    ee_link=options.ee_link,
                ),
            )
        return
    embodiment = get_embodiment("mano" if options.source == "vitra" else options.source)
    suffix = EPISODE_SUFFIX.get(options.source, ".npz")
    for path in paths:
        if not path.endswith(suffix):
            raise InputError(f"{path}: expected a {suffix} file for --from {options.source}")
        if options.source == "vitra":
            yield read_vitra(path)
        elif isinstance(embodiment, MappedHand):
            yield read_native(path, mapped_embodiment(options.source, options.finger_map))
        else:
            yield read_mano(path, pose_space=options.mano_pose, mano_model=options.mano_model)


def to_episode(source: SourceEpisode, options: ConvertOptions, n_points: int | None) -> Episode:
    jaas, mask = source.embodiment.to_jaas(source.native, source.hands)
    mask = np.broadcast_to(mask, jaas.shape).copy()
    if source.valid is not None:
        mask[~source.valid] = False  # a frame without labels observes no slot
    for side, seen in (source.hand_valid or {}).items():
        mask[~seen, hand_slice(side)] = False  # nor do a hand's slots in a frame that lost that hand
    task = options.task or source.task or "default"
    action = action_mask = None
    if source.action is not None:
        action, action_mask = source.embodiment.to_jaas(source.action, source.hands)
        action_mask = np.broadcast_to(action_mask, action.shape).copy()
    size = options.image_size
    points = source.object_points
    if points is not None and n_points is not None and len(points) != n_points:
        rng = np.random.default_rng(0)
        points = points[np.sort(rng.choice(len(points), n_points, replace=len(points) < n_points))]
    return Episode(
        jaas=jaas,
        jaas_mask=mask,
        native=source.native.astype(np.float32),
        domain=options.domain or source.domain or DEFAULT_DOMAIN.get(source.embodiment.name, source.embodiment.name),
        task=task,
        instruction=options.instruction or source.instruction or task.replace("_", " "),
        image=source.image if source.image is None or not options.image_size else resize_images(source.image, size),
        tactile=source.tactile,
        object_points=points,
        object_pose=source.object_pose,
        action=action,
        action_mask=action_mask,
        origin=source.origin or source.path,
    )


def finger_map(options: ConvertOptions) -> str:
    """The finger map the conversion uses; InputError where the source cannot use the one asked for."""
    if options.source == "lerobot":
        if options.finger_map not in (None, "slots"):
            raise InputError("--finger-map: a LeRobot data set maps by its mapping file's slots")
        return "slots"
    return mapping_for("mano" if options.source == "vitra" else options.source, options.finger_map)


FINGER_MAP_NOTES = {
    "fingertips": "the canonical hand's pose that puts its fingertips where the robot's are",
    "slots": "the direct slot map",
}


def convert(inputs: list[str], out: str | None, options: ConvertOptions) -> str:
    """Convert every input into one store at ``out`` (default beside the first input); returns its path."""
    fingers = finger_map(options)
    paths = expand_inputs(inputs, options.source)
    out = out or default_out(paths[0])
    sources = read_sources(paths, options)
    first = next(sources, None)
    if first is None:
        raise InputError("the inputs hold no episode")
    fps = options.fps or first.fps
    if fps is None:
        raise InputError(f"{first.path}: no 'fps' in the input; pass --fps N (frames per second)")
    n_points = None if first.object_points is None else len(first.object_points)
    provenance = {
        "tool": "jaas-map",
        "version": __version__,
        "inputs": paths,
        "from": options.source,
        "finger_map": fingers,
        "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }
    resampled = 0
    with StoreWriter(
        out,
        embodiment=first.embodiment.name,
        fps=fps,
        frame=options.frame,
        provenance=provenance,
        overwrite=options.overwrite,
    ) as writer:
        converted = ((source, to_episode(source, options, n_points)) for source in sources)
        for source, episode in _with_progress(
            (first, to_episode(first, options, n_points)), _prefetched(converted), paths, options
        ):
            if options.fps is None and source.fps is not None and source.fps != fps:
                raise InputError(f"{source.path}: fps {source.fps} differs from {fps} of {first.path}; pass --fps")
            if source.embodiment.name != first.embodiment.name:
                raise InputError(
                    f"{source.path}: embodiment {source.embodiment.name} differs from {first.embodiment.name}"
                )
            resampled += source.object_points is not None and len(source.object_points) != n_points
            writer.add(episode)
            for text in source.notes:
                writer.add_note(text)
    note(f"jaas-map: finger map {fingers} ({FINGER_MAP_NOTES[fingers]})", quiet=options.quiet)  # once it worked
    for text in writer.notes:
        note(f"jaas-map: {text}", quiet=options.quiet)
    if resampled:
        note(f"jaas-map: resampled the object points of {resampled} episodes to {n_points} points", quiet=options.quiet)
    return out


def _prefetched(items):
    """The items of an iterator, each produced on a worker thread while the caller handles the one before: reading
    and mapping the next input overlaps with compressing and writing the current one."""
    items = iter(items)
    with ThreadPoolExecutor(max_workers=1) as pool:
        pending = pool.submit(next, items, None)
        while (item := pending.result()) is not None:
            pending = pool.submit(next, items, None)
            yield item


def _with_progress(first, rest, paths: list[str], options: ConvertOptions):
    """The episodes, with a progress bar over the input files (one episode per file)."""
    yield first
    if options.source == "lerobot":
        yield from rest
        return
    remaining = iter(rest)
    for _ in progress(paths[1:], "jaas-map", quiet=options.quiet):
        yield next(remaining)
