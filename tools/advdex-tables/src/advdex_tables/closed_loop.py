"""Tables 2 and 3 and the few-shot figure (``advdex-tables table2 table3 fewshot``): closed-loop success rates
of post-trained policies over the trial protocol of ``advdex-eval trials`` (docs/tables.md).

- Table 2: each method pretrained (its recipe, on the mixture) and post-trained on DexH13 demonstrations of the
  five seen tasks; trials of the seen tasks, and of grasp_single with unseen objects and in the unseen
  environment. w/o Pre-train is post-trained from random weights.
- Table 3: co-training on those DexH13 demonstrations and glove demonstrations of the four human-only tasks
  (disjoint task sets); trials of the human-only tasks on the DexH13. w/o Adv (Pre-train) pretrains without
  the adversary and post-trains with it, w/o Adv (Post-train) the other way round.
- Few-shot: the pretrained checkpoint as it is (0 demonstrations) and fine-tuned on 5 and 20 DexH13 grasp_single
  demonstrations; trials of grasp_single.

Until a policy grasps in closed loop (the learning issue), only the smoke profile runs: every other profile
stops with exit 2 instead of printing the success rates of policies that do not grasp."""

from __future__ import annotations

import json
from pathlib import Path

from advdex_common.errors import InputError
from advdex_common.store import open_store
from advdex_eval.tasks import HUMAN_ONLY_TASKS, SEEN_TASKS
from advdex_tables import paper
from advdex_tables.commands import Log, options
from advdex_tables.data import Source, build_store
from advdex_tables.profiles import Profile
from advdex_tables.table1 import pretrained
from advdex_tables.training import train

ROBOT = {task: Source(f"dexh13-{task}", "dexh13", task, seed=6) for task in SEEN_TASKS}
HUMAN = {task: Source(f"glove-{task}", "mano", task, seed=7) for task in HUMAN_ONLY_TASKS}
FEW_SHOT = Source("dexh13-fewshot", "dexh13", "grasp_single", seed=8)
# row -> (pretraining recipe or None: no pretraining, post-training recipe)
TABLE2_ROWS = {
    "pi0.5": ("pi05-style", "pi05-style"),
    "VITRA": ("vitra-style", "vitra-style"),
    "w/o Pre-train": (None, "no-pretrain"),
    "w/o OmniShare": ("no-omnishare", "no-omnishare"),
    "w/o Adv": ("no-adv", "no-adv"),
    "Ours": ("ours", "ours"),
}
TABLE2_RUNS = {  # (tasks, variant) of one trials run -> the columns it fills, one per task
    (",".join(SEEN_TASKS), "default"): dict(zip(paper.TABLE2_COLUMNS, SEEN_TASKS, strict=False)),
    ("grasp_single", "unseen_objects"): {"Unseen Objects": "grasp_single"},
    ("grasp_single", "unseen_env"): {"Unseen Environment": "grasp_single"},
}
TABLE3_ROWS = {
    "pi0.5": ("pi05-style", "pi05-style"),
    "VITRA": ("vitra-style", "vitra-style"),
    "w/o Adv (Pre-train)": ("no-adv", "ours"),
    "w/o Adv (Post-train)": ("ours", "no-adv"),
    "Ours": ("ours", "ours"),
}
FEWSHOT_ROWS = {
    "pi0.5": "pi05-style",
    "VITRA": "vitra-style",
    "w/o OmniShare": "no-omnishare",
    "w/o Adv": "no-adv",
    "Ours": "ours",
}


def check_ready(target: str, profile: Profile) -> None:
    """Exit 2 (bad input) unless the profile has a closed-loop protocol."""
    if profile.trials is None:
        raise InputError(
            f"{target} at PROFILE={profile.name} waits for the learning issue's recipe (its N demonstrations and "
            "training budget): no policy grasps in closed loop yet, and the success rates of policies that do not "
            "grasp would mean nothing (docs/tables.md); PROFILE=smoke runs the pipeline end to end"
        )


def _complete(summary: Path) -> bool:
    return summary.exists() and json.loads(summary.read_text())["complete"]


def run_trials(log: Log, work: Path, ckpt: Path, name: str, tasks: str, variant: str, profile: Profile) -> dict:
    """``advdex-eval trials`` of the checkpoint (the first ``profile.trials`` of each task's 20); its summary."""
    out = work / "trials" / name
    fields = dict(policy=ckpt, tasks=tasks, variant=variant, trials=profile.trials, seed=0, workers=0)
    fields |= dict(image_size=profile.image_size, time_limit=profile.time_limit, out=out)
    command = ["advdex-eval", "trials", *options(**fields), "--overwrite", "--quiet"]
    log.stage(out / "summary.json", command, done=_complete)
    return json.loads((out / "summary.json").read_text())


def _cell(summary: dict, task: str) -> dict:
    t = summary["tasks"][task]
    return {"n_success": t["n_success"], "n_trials": t["n_trials"], "rate": t["success_rate"], "ci95": t["ci95"]}


def _posttrained(log: Log, work: Path, profile: Profile, pre: str | None, post: str, stores, name: str) -> Path:
    init = None if pre is None else pretrained(log, work, profile, pre, seed=0)
    return train(
        log, work / "runs" / f"posttrain-{name}", post, stores, profile, steps=profile.posttrain_steps, init=init
    )


def _robot_stores(log: Log, work: Path, profile: Profile) -> list[tuple[Path, int]]:
    return [(build_store(log, work, s, profile.robot_demos, profile.image_size), 1) for s in ROBOT.values()]


def table2(log: Log, work: Path, profile: Profile) -> dict:
    check_ready("table2", profile)
    robot = _robot_stores(log, work, profile)
    rows = {}
    for row, (pre, post) in TABLE2_ROWS.items():
        ckpt = _posttrained(log, work, profile, pre, post, robot, f"table2-{post}")
        rows[row] = {}
        for (tasks, variant), columns in TABLE2_RUNS.items():
            summary = run_trials(log, work, ckpt, f"table2-{post}-{variant}", tasks, variant, profile)
            rows[row] |= {column: _cell(summary, task) for column, task in columns.items()}
    return {"rows": rows, "columns": list(paper.TABLE2_COLUMNS)}


def table3(log: Log, work: Path, profile: Profile) -> dict:
    check_ready("table3", profile)
    robot = _robot_stores(log, work, profile)
    human = [(build_store(log, work, s, profile.robot_demos, profile.image_size), 1) for s in HUMAN.values()]
    robot_tasks = {t for store, _ in robot for t in open_store(str(store)).tasks}
    if robot_tasks & set(HUMAN_ONLY_TASKS):  # the paper's mutually exclusive task sets
        raise AssertionError(f"the robot demonstrations hold human-only tasks {sorted(robot_tasks & set(HUMAN))}")
    rows = {}
    for row, (pre, post) in TABLE3_ROWS.items():
        ckpt = _posttrained(log, work, profile, pre, post, robot + human, f"table3-{pre}-{post}")
        summary = run_trials(log, work, ckpt, f"table3-{pre}-{post}", ",".join(HUMAN_ONLY_TASKS), "default", profile)
        rows[row] = {
            column: _cell(summary, task) for column, task in zip(paper.TABLE3_COLUMNS, HUMAN_ONLY_TASKS, strict=True)
        }
    return {"rows": rows, "columns": list(paper.TABLE3_COLUMNS)}


def fewshot(log: Log, work: Path, profile: Profile, results: Path) -> dict:
    check_ready("fewshot", profile)
    rows = {}
    for row, recipe in FEWSHOT_ROWS.items():
        rows[row] = {}
        for shots in profile.shots:
            ckpt = pretrained(log, work, profile, recipe, seed=0)
            if shots:
                store = build_store(log, work, FEW_SHOT, shots, profile.image_size)
                ckpt = train(
                    log,
                    work / "runs" / f"fewshot-{recipe}-{shots}",
                    recipe,
                    [(store, 1)],
                    profile,
                    steps=profile.posttrain_steps,
                    init=ckpt,
                )
            summary = run_trials(log, work, ckpt, f"fewshot-{recipe}-{shots}", "grasp_single", "default", profile)
            rows[row][str(shots)] = _cell(summary, "grasp_single")
    figure = results / "fewshot.png"
    plot_fewshot(rows, profile.shots, figure)
    return {"rows": rows, "shots": list(profile.shots), "figures": [str(figure)]}


def plot_fewshot(rows: dict, shots: tuple[int, ...], out: Path) -> None:
    """Grouped bars: success rate per method at each number of demonstrations, with the Wilson intervals."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from advdex_common.files import write_atomic

    fig, ax = plt.subplots(figsize=(6, 3.5), dpi=120)
    width = 0.8 / len(rows)
    for k, (row, cells) in enumerate(rows.items()):
        rates = np.array([100 * cells[str(s)]["rate"] for s in shots])
        ci = np.array([[100 * c for c in cells[str(s)]["ci95"]] for s in shots])
        ax.bar(
            np.arange(len(shots)) + k * width,
            rates,
            width,
            yerr=[rates - ci[:, 0], ci[:, 1] - rates],
            capsize=2,
            label=row,
        )
    ax.set_xticks(np.arange(len(shots)) + 0.4 - width / 2, [f"{s} demos" for s in shots])
    ax.set_ylabel("grasp_single success (%)")
    ax.set_ylim(0, 100)
    ax.legend(fontsize=7)
    fig.tight_layout()
    write_atomic(out, lambda tmp: fig.savefig(tmp, format="png"))
    plt.close(fig)


def _format(cell: dict, theirs: float | None) -> str:
    low, high = cell["ci95"]
    text = f"{cell['n_success']}/{cell['n_trials']} ({100 * cell['rate']:.0f}% [{100 * low:.0f}, {100 * high:.0f}])"
    return text if theirs is None else f"{text} (paper {theirs})"


def markdown(result: dict, theirs: dict) -> str:
    """A success table in the paper's layout: successes / trials, the rate with its Wilson 95% interval, and
    the paper's rate beside."""
    columns = result["columns"]
    lines = ["| Method | " + " | ".join(columns) + " |", "|---|" + "--:|" * len(columns)]
    for row, cells in result["rows"].items():
        paper_row = theirs.get(row, (None,) * len(columns))
        lines.append(
            f"| {row} | " + " | ".join(_format(cells[c], p) for c, p in zip(columns, paper_row, strict=True)) + " |"
        )
    return "\n".join(lines) + "\n"


def table2_markdown(result: dict, profile: Profile) -> str:
    return markdown(result, paper.TABLE2) + "\nUnseen Objects and Unseen Environment: grasp_single in those variants.\n"


def table3_markdown(result: dict, profile: Profile) -> str:
    return markdown(result, paper.TABLE3)


def fewshot_markdown(result: dict, profile: Profile) -> str:
    table = {"rows": result["rows"], "columns": [str(s) for s in result["shots"]]}
    text = markdown(table, {}).replace("| Method |", "| Method (demonstrations) |", 1)
    return text + f"\nThe paper's few-shot figure gives no numbers; its text: {paper.FEWSHOT_CLAIM}.\n"
