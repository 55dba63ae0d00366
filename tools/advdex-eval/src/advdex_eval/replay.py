"""``advdex-eval replay``: a store's actions played back from its episodes' own initial states, the success rate
any policy cloned from that store can at best reach (its replay ceiling; docs/advdex-eval.md, "Replay")."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from advdex_common.cli import EXIT_INTERRUPTED, note, paths_from_args_or_stdin
from advdex_common.errors import InputError

SIM_EMBODIMENT = {"dexh13": "dexh13", "gripper": "gripper", "mano": "mano"}  # store embodiment -> TaskEnv's
IMAGE_SIZE = 16  # the replay policy needs no image, so the workers never render; the env still takes a size
# JAAS rad: the grasp margin (sim.grasp_margin) of a store whose actions are next states, none for recorded commands;
# chosen on other demonstrations than those of the measured table (docs/advdex-eval.md, "Grasp margin")
OBSERVED_STATES_MARGIN = 0.2
FINGER_MAP_HELP = (
    "how the store's JAAS actions map to the hand: fingertips (retargeted) or slots (the direct slot map) "
    "[fingertips on the DexH13, slots on the others]"
)
MARGIN_HELP = (
    f"JAAS rad a finger touching an object closes past the actions [{OBSERVED_STATES_MARGIN:g} where they "
    "are next states, 0 where they are recorded commands]"
)


def replay_plan(store, first: int | None):
    """The trials of the store's episodes that start from a simulated state (their origin), in store order."""
    from advdex_common.store.origin import SimOrigin
    from advdex_eval.runner.plan import Trial
    from advdex_eval.tasks import TrialSpec

    origins = [(e, SimOrigin.parse(text)) for e, text in enumerate(store.origins)]
    origins = [(e, o) for e, o in origins if o is not None][:first]
    if not origins:
        raise InputError(
            f"{store.url}: no episode records a simulated initial state (meta/episode_origin); "
            "replay needs demonstrations of advdex-eval demos converted by jaas-map"
        )
    variants = sorted({o.variant for _, o in origins})
    if len(variants) > 1:
        raise InputError(
            f"{store.url}: its episodes come from several variants ({', '.join(variants)}); "
            "replay one variant at a time"
        )
    trials = [Trial(k, k, TrialSpec(o.task, o.region, o.seed, o.variant)) for k, (_, o) in enumerate(origins)]
    return trials, variants[0]


def replay_command(
    store_url: Annotated[str | None, typer.Argument(metavar="STORE", help="a JAAS store [stdin]")] = None,
    embodiment: Annotated[str | None, typer.Option(help="dexh13, mano or gripper [the store's own]")] = None,
    episodes: Annotated[int | None, typer.Option(min=1, help="the first N episodes [all]")] = None,
    workers: Annotated[int, typer.Option(min=1, help="worker processes")] = 1,
    control_hz: Annotated[float | None, typer.Option(min=0.1, help="control rate [the store's fps]")] = None,
    replan: Annotated[int, typer.Option(min=1, help="chunk steps executed before the next chunk")] = 8,
    grasp_margin: Annotated[float | None, typer.Option(min=0, metavar="RAD", help=MARGIN_HELP)] = None,
    finger_map: Annotated[str | None, typer.Option(help=FINGER_MAP_HELP)] = None,
    out: Annotated[Path | None, typer.Option(help="results directory [eval/replay-<store>-<embodiment>]")] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print the summary JSON instead of its path")] = False,
    trial_timeout: Annotated[float, typer.Option(min=1, help="seconds before a trial's worker counts as hung")] = 600,
    overwrite: Annotated[bool, typer.Option(help="replace existing results")] = False,
    quiet: Annotated[bool, typer.Option(help="no progress or table on stderr")] = False,
) -> None:
    """Replay a store's actions (the commands where recorded, else the next states) from each episode's own
    initial state and report the success rate: the ceiling of a policy that clones the store."""
    from advdex_common.store import open_store
    from advdex_eval.cli import report
    from advdex_eval.runner.registry import PolicyContext, resolve_policy, run_mapping
    from advdex_eval.runner.run import evaluate
    from advdex_eval.runner.workers import WorkerConfig, worker_threads
    from advdex_eval.sim.rates import PHYSICS_HZ

    urls = paths_from_args_or_stdin([store_url] if store_url else None)
    if len(urls) != 1:
        raise InputError(f"replay takes one store, got {len(urls)}")
    store = open_store(urls[0])
    embodiment = embodiment or SIM_EMBODIMENT.get(store.embodiment)
    if embodiment not in SIM_EMBODIMENT.values():
        raise InputError(
            f"{store.url}: embodiment {store.embodiment!r} has no simulated hand; pass --embodiment "
            f"({', '.join(SIM_EMBODIMENT.values())})"
        )
    plan, variant = replay_plan(store, episodes)
    tasks = list(dict.fromkeys(t.spec.task for t in plan))
    control_hz = control_hz or float(store.fps)
    if grasp_margin is None:
        grasp_margin = 0.0 if store.has_actions else OBSERVED_STATES_MARGIN
    spec = resolve_policy(f"replay:{store.url}")
    mapping = run_mapping(spec, embodiment, finger_map)
    out = out or Path("eval") / f"replay-{Path(store.url.rstrip('/')).name}-{embodiment}"
    settings = {
        "control_hz": control_hz,
        "physics_hz": PHYSICS_HZ,
        "replan": replan,
        "image_size": IMAGE_SIZE,
        "time_limit_s": None,
        "grasp_margin": grasp_margin,
        "finger_map": mapping,
    }
    run = {
        "policy": spec.label,
        "seed": None,
        "embodiment": embodiment,
        "variant": variant,
        "trials_per_task": None,
        "settings": settings,
    }
    context = PolicyContext(embodiment, tuple(tasks), control_hz, 0)
    config = WorkerConfig(
        spec,
        context,
        embodiment=embodiment,
        variant=variant,
        image_size=IMAGE_SIZE,
        control_hz=control_hz,
        physics_hz=PHYSICS_HZ,
        replan=replan,
        grasp_margin=grasp_margin,
        mapping=mapping,
        threads=worker_threads(workers),
    )
    actions = "recorded commands" if store.has_actions else "next states"
    note(
        f"replaying {len(plan)} episodes of {store.url} ({actions}) on {embodiment} (finger map {mapping}), "
        f"grasp margin {grasp_margin:g} rad, {workers} worker(s) -> {out}",
        quiet=quiet,
    )
    outcome = evaluate(
        plan,
        run,
        tasks,
        config,
        out,
        workers=workers,
        timeout_s=trial_timeout,
        plan_size=len(plan),
        overwrite=overwrite,
        quiet=quiet,
    )
    if outcome.interrupted:
        note(f"interrupted: {outcome.summary['n_done']} of {len(plan)} replays written to {outcome.path}")
        raise typer.Exit(EXIT_INTERRUPTED)
    report(outcome.summary, outcome.path, as_json=as_json, markdown=None, quiet=quiet)
