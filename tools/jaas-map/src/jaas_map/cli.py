"""The ``jaas-map`` command: convert trajectories into JAAS stores, and inspect, validate and merge stores.

Each command imports what it runs (zarr, scipy, pyarrow...) in its body, so ``jaas-map --help`` loads typer only."""

from __future__ import annotations

import json
import math
import sys
from enum import StrEnum
from typing import Annotated

import typer

from advdex_common.cli import emit, paths_from_args_or_stdin, run_cli, stderr
from advdex_common.errors import InputError

COMMANDS = ("convert", "inspect", "validate", "merge", "example", "keypoints", "export")
EXPORT_FORMATS = ("diffusion_policy", "lerobot")
app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Convert MANO, DexH13, gripper and other trajectories into masked JAAS Zarr stores. "
    "`jaas-map --from mano in.npz` is short for `jaas-map convert --from mano in.npz`.",
)


class Frame(StrEnum):
    world = "world"
    camera = "camera"


class ActionSource(StrEnum):
    next_state = "next_state"
    action = "action"


class PoseSpace(StrEnum):
    flat = "flat"
    mean = "mean"


@app.command("convert")
def convert_command(
    inputs: Annotated[list[str] | None, typer.Argument(help="files, directories or globs; stdin when omitted")] = None,
    source: Annotated[
        str, typer.Option("--from", help="mano | vitra | dexh13 | gripper | hand:FILE.yaml | lerobot")
    ] = ...,
    out: Annotated[str | None, typer.Option(help="store path or URL (default: <stem>.jaas.zarr beside input)")] = None,
    domain: Annotated[str | None, typer.Option(help="domain label, e.g. human_glove, human_video, dexh13")] = None,
    task: Annotated[str | None, typer.Option(help="task name (overrides the files' own)")] = None,
    instruction: Annotated[str | None, typer.Option(help="language instruction (overrides the files' own)")] = None,
    fps: Annotated[float | None, typer.Option(help="frames per second (overrides the files' own)")] = None,
    frame: Annotated[Frame, typer.Option(help="reference frame of positions")] = Frame.world,
    mapping: Annotated[str | None, typer.Option(help="LeRobot mapping file (with --from lerobot)")] = None,
    finger_map: Annotated[
        str | None,
        typer.Option(
            help="how a robot hand's joints map to the JAAS finger slots: fingertips (the canonical hand's pose "
            "that puts its fingertips where the robot's are) or slots (the direct slot map) [fingertips for "
            "dexh13, slots otherwise]"
        ),
    ] = None,
    mano_pose: Annotated[
        PoseSpace, typer.Option(help="MANO hand_pose relative to the flat hand or mean")
    ] = PoseSpace.flat,
    mano_model: Annotated[
        str | None, typer.Option(help="directory of your MANO model files: the subject's wrist joint from betas")
    ] = None,
    overwrite: Annotated[bool, typer.Option(help="replace an existing store at --out")] = False,
    quiet: Annotated[bool, typer.Option(help="no progress on stderr")] = False,
    scale: Annotated[
        float, typer.Option(help="multiply input lengths (positions, object points) by this: 0.001 for millimetres")
    ] = 1.0,
    image_size: Annotated[
        int | None, typer.Option(help="resize images to N x N pixels (bilinear, antialiased)")
    ] = None,
    camera: Annotated[
        str | None, typer.Option(help="LeRobot camera feature for data/image (several: required; none: no images)")
    ] = None,
    actions: Annotated[
        ActionSource, typer.Option(help="LeRobot: the store's actions are the next states or the action column")
    ] = ActionSource.next_state,
    urdf: Annotated[str | None, typer.Option(help="LeRobot arm of joint angles: its URDF (with --ee-link)")] = None,
    ee_link: Annotated[str | None, typer.Option(help="the URDF link whose pose is the wrist (with --urdf)")] = None,
) -> None:
    """Convert trajectories into one JAAS store and print its path."""
    from jaas_map.convert import ConvertOptions, convert

    if fps is not None and not fps > 0:
        raise InputError(f"--fps must be positive, got {fps}")
    if not (math.isfinite(scale) and scale > 0):
        raise InputError(f"--scale must be a positive number, got {scale}")
    if image_size is not None and image_size < 1:
        raise InputError(f"--image-size must be a positive number of pixels, got {image_size}")
    lerobot_only = {
        "--mapping": mapping,
        "--camera": camera,
        "--urdf": urdf,
        "--ee-link": ee_link,
        "--actions action": actions == ActionSource.action or None,
    }
    misplaced = [name for name, value in lerobot_only.items() if value is not None]
    if source != "lerobot" and misplaced:
        raise InputError(f"{', '.join(misplaced)}: only with --from lerobot")
    options = ConvertOptions(
        source=source,
        domain=domain,
        task=task,
        instruction=instruction,
        fps=fps,
        frame=frame.value,
        mapping=mapping,
        finger_map=finger_map,
        mano_pose=mano_pose.value,
        mano_model=mano_model,
        overwrite=overwrite,
        quiet=quiet,
        scale=scale,
        image_size=image_size,
        camera=camera,
        actions=actions.value,
        urdf=urdf,
        ee_link=ee_link,
    )
    emit(convert(paths_from_args_or_stdin(inputs), out, options))


@app.command("inspect")
def inspect_command(
    store: Annotated[str | None, typer.Argument(help="store path or URL; stdin when omitted")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the summary as JSON on stdout")] = False,
    stats: Annotated[bool, typer.Option(help="also print per-slot statistics")] = False,
    quiet: Annotated[bool, typer.Option(help="no tables on stderr, only the path on stdout")] = False,
) -> None:
    """Summarise a store: episodes, frames, domains, tasks, mask coverage, stats, streams."""
    from advdex_common.store import open_store
    from jaas_map.inspect_store import coverage_table, overview_table, stats_table, summarize

    for url in paths_from_args_or_stdin([store] if store else None):
        summary = summarize(open_store(url))
        if as_json:
            print(json.dumps(summary))
            continue
        if not quiet:
            stderr.print(overview_table(summary))
            stderr.print(coverage_table(summary))
            if stats:
                stderr.print(stats_table(summary))
        emit(url)


@app.command("validate")
def validate_command(
    store: Annotated[str | None, typer.Argument(help="store path or URL")] = None,
    quick: Annotated[bool, typer.Option(help="check only metadata and chunk presence, decode no chunk")] = False,
) -> None:
    """Check a store against the format, decode every chunk and check every float is finite; exit 0 and print
    its path, or exit 2 saying what is wrong (store, array, chunk or first bad index)."""
    from advdex_common.store import open_store

    for url in paths_from_args_or_stdin([store] if store else None):
        with open_store(url) as opened:
            if not quick:
                opened.verify()
        emit(url)


@app.command("merge")
def merge_command(
    stores: Annotated[list[str] | None, typer.Argument(help="stores to concatenate; stdin when omitted")] = None,
    out: Annotated[str, typer.Option(help="the merged store")] = ...,
    overwrite: Annotated[bool, typer.Option(help="replace an existing store at --out")] = False,
    drop_partial: Annotated[bool, typer.Option(help="leave out optional arrays only some inputs have")] = False,
) -> None:
    """Concatenate stores of the same JAAS version into one (statistics recomputed)."""
    from advdex_common.store import merge_stores

    urls = paths_from_args_or_stdin(stores)
    provenance = {"tool": "jaas-map merge", "inputs": urls}
    emit(merge_stores(urls, out, overwrite=overwrite, provenance=provenance, drop_partial=drop_partial))


@app.command("keypoints")
def keypoints_command(
    store: Annotated[str | None, typer.Argument(help="store path or URL; stdin when omitted")] = None,
    out: Annotated[str, typer.Option(help="the .npz to write")] = ...,
    overwrite: Annotated[bool, typer.Option(help="replace an existing --out")] = False,
) -> None:
    """Write the 21 keypoints per hand of every frame (metres, OpenPose order, NaN where masked) to an .npz."""
    from advdex_common.store import open_store
    from jaas_map.keypoints import write_keypoints

    emit(write_keypoints(open_store(_one_store(store)), out, overwrite=overwrite))


@app.command("export")
def export_command(
    store: Annotated[str | None, typer.Argument(help="store path or URL; stdin when omitted")] = None,
    fmt: Annotated[
        str, typer.Option("--format", help="diffusion_policy (a Zarr v2 replay buffer) | lerobot (a v3.0 data set)")
    ] = ...,
    out: Annotated[str, typer.Option(help="the exported data set")] = ...,
    overwrite: Annotated[bool, typer.Option(help="replace an existing --out")] = False,
) -> None:
    """Write a store in another toolkit's format and print its path."""
    from advdex_common.store import open_store
    from jaas_map.export.diffusion_policy import export_diffusion_policy
    from jaas_map.export.lerobot import export_lerobot

    if fmt not in EXPORT_FORMATS:
        raise InputError(f"unknown export format {fmt!r}; expected one of {', '.join(EXPORT_FORMATS)}")
    exporter = export_lerobot if fmt == "lerobot" else export_diffusion_policy
    emit(exporter(open_store(_one_store(store)), out, overwrite=overwrite))


@app.command("example")
def example_command(
    fmt: Annotated[str, typer.Argument(help="mano | dexh13 | gripper")],
    out_dir: Annotated[str, typer.Option("--out", help="directory for the .npz files")] = "examples",
    n: Annotated[int, typer.Option("-n", help="number of episodes")] = 2,
    frames: Annotated[int, typer.Option(help="frames per episode")] = 40,
) -> None:
    """Write small synthetic example episodes in a native input format and print their paths."""
    from jaas_map.examples import FORMATS, write_examples

    if fmt not in FORMATS:
        raise InputError(f"unknown example format {fmt!r}; expected one of {', '.join(FORMATS)}")
    if n < 1 or frames < 1:
        raise InputError(f"-n and --frames must be positive, got {n} and {frames}")
    for path in write_examples(fmt, out_dir, n=n, frames=frames):
        emit(path)


def _one_store(store: str | None) -> str:
    """The one store a command reads: the argument, or the single path on stdin."""
    urls = paths_from_args_or_stdin([store] if store else None)
    if len(urls) != 1:
        raise InputError(f"expected one store, got {len(urls)}: {', '.join(urls)}")
    return urls[0]


def main() -> None:
    args = sys.argv[1:]
    if args and args[0] not in COMMANDS and args[0] not in ("--help", "-h"):
        sys.argv.insert(1, "convert")
    run_cli(app)
