"""Why a trained policy fails in closed loop: two diagnostics behind docs/policy.md, "Closed loop still fails".

``takeover`` (DAgger with the scripted planner as the expert): from each episode's own initial state the
checkpoint drives for K control steps (K uniform in [KMIN, KMAX], seeded per episode and round), then the planner
takes over from the state reached; the planner's part is written as a demonstration (.npz, the demos format) when
it succeeds. ``jaas-map --from dexh13`` turns the folder into a store to train on beside the original demos.

``oracle-store`` / ``oracle-trials`` (is it localisation?): a copy of a store whose state carries the target
object's position in the left wrist's translation slots (unused by a right hand), and closed-loop trials whose
state is given that position from the simulator. A policy trained so knows where the target is without vision.
With ``--full`` the state also carries the target's yaw (cos and sin of 1, 2 and 4 times it: the symmetries of
the catalogue's shapes) and the box's position, in the free left-hand slots 57-64: everything the scripted
planner reads of the scene, so what is left to learn is the motion itself.

``perturbed-replay`` (how precise must a command be?): each demonstration's recorded commands replayed from its
own initial state, open loop, as recorded and perturbed: the fingers' commands a fraction less closed (towards
the first frame's), a constant horizontal wrist offset (a direction drawn per demonstration), independent wrist
noise per step, and a one-step lag; the last command is held for 4 s after the recording ends.

    uv run python bench/diag_closed_loop.py perturbed-replay DEMO_DIR [--demos 10]
    uv run python bench/diag_closed_loop.py takeover CKPT STORE OUT_DIR [--rounds 1] [--kmin 5] [--kmax 50]
    uv run python bench/diag_closed_loop.py oracle-store STORE OUT_STORE [--full]
    uv run python bench/diag_closed_loop.py oracle-trials CKPT [--trials 20] [--origins STORE] [--full]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import tempfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import zarr

ORACLE = slice(54, 57)  # left.wrist translation: free in a right-hand store
FULL_ORACLE = slice(54, 65)  # + the target's yaw features (6) and the box's x, y: left-hand slots
STEP = 8  # chunk steps executed per call, as trials --replan 8


class Takeover:
    """The learner for the first K steps, then the scripted planner from the state it reached."""

    needs_image = True

    def __init__(self, learner, expert, kmin: int, kmax: int):
        self.learner, self.expert, self.kmin, self.kmax = learner, expert, kmin, kmax
        self.rng, self.round = np.random.default_rng(0), 0

    def reseed(self, seed: int) -> None:
        seed = int(np.random.SeedSequence([seed, self.round]).generate_state(1)[0])
        self.rng = np.random.default_rng(seed)
        self.learner.reseed(seed)
        self.expert.reseed(seed)

    def bind_env(self, env) -> None:
        self.expert.bind_env(env)

    def reset(self, task: str, instruction: str) -> None:
        self.task, self.instruction = task, instruction
        self.learner.reset(task, instruction)
        self.k, self.given, self.switched = int(self.rng.integers(self.kmin, self.kmax + 1)), 0, False

    def act(self, observation):
        if self.given < self.k:
            chunk, mask = self.learner.act(observation)
            rows = min(len(chunk), STEP, self.k - self.given)
            self.given += rows
            return chunk[:rows], np.broadcast_to(mask, chunk.shape)[:rows]
        if not self.switched:
            self.expert.reset(self.task, self.instruction)
            self.switched = True
        return self.expert.act(observation)


class FromSwitch:
    """The demonstration recorder from the takeover on; its first frame has no command before it."""

    def __init__(self, recorder, policy: Takeover):
        self.recorder, self.policy = recorder, policy

    def begin(self, trial) -> None:
        self.count = 0
        self.recorder.begin(trial)

    def __call__(self, env) -> None:
        if self.count == self.policy.k:
            command, env.command = env.command, None
            self.recorder(env)
            env.command = command
        elif self.count > self.policy.k:
            self.recorder(env)
        self.count += 1


def oracle_features(target_pose: np.ndarray, box_xy: np.ndarray | None) -> np.ndarray:
    """The oracle slots' values for (..., 7) target poses (position, w-first quaternion): the target's position,
    then with the box's (x, y) (``--full``) the target's yaw as cos / sin of 1, 2 and 4 times it, and the box's
    position."""
    pose = np.asarray(target_pose, float)
    if box_xy is None:
        return pose[..., :3].astype(np.float32)
    w, x, y, z = np.moveaxis(pose[..., 3:7], -1, 0)
    turns = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))[..., None] * np.array([1, 2, 4])
    yaw = np.stack([np.cos(turns), np.sin(turns)], -1).reshape(*turns.shape[:-1], 6)
    box = np.broadcast_to(box_xy, (*pose.shape[:-1], 2))
    return np.concatenate([pose[..., :3], yaw, box], -1).astype(np.float32)


class Oracle:
    """A checkpoint policy whose state carries the target's position (ORACLE slots), or with ``full`` its
    position, yaw and the box's position (FULL_ORACLE), from the simulator."""

    needs_image = True

    def __init__(self, inner, full: bool = False):
        self.inner, self.full = inner, full
        self.slots = FULL_ORACLE if full else ORACLE

    def reseed(self, seed: int) -> None:
        self.inner.reseed(seed)

    def bind_env(self, env) -> None:
        self.env = env

    def reset(self, task: str, instruction: str) -> None:
        self.inner.reset(task, instruction)

    def act(self, observation):
        state, mask = np.array(observation["state"], np.float32), np.array(observation["state_mask"], bool)
        box = np.asarray(self.env.info["receptacle"]["pos"], float)[:2] if self.full else None
        state[self.slots] = oracle_features(self.env.object_pose(self.env.info["target"]), box)
        mask[self.slots] = True
        seen = {**{k: observation[k] for k in ("image", "instruction", "time")}, "state": state, "state_mask": mask}
        chunk, chunk_mask = self.inner.act(seen)
        chunk_mask = np.array(chunk_mask)
        chunk_mask[..., 54:] = False  # the left hand is the oracle's, not a command
        return chunk, chunk_mask


def policies(ckpt: str, task: str):
    from advdex_eval.runner.registry import PolicyContext, build_policy, resolve_policy

    return build_policy(resolve_policy(ckpt), PolicyContext("dexh13", (task,), 10.0, 0))


def takeover(args) -> None:
    from advdex_common.store import open_store
    from advdex_eval.demo_recorder import Recorder, RecordSettings
    from advdex_eval.env import TaskEnv
    from advdex_eval.planner.policy import ScriptedPolicy
    from advdex_eval.replay import replay_plan
    from advdex_eval.runner.execute import run_trial
    from advdex_eval.runner.plan import Trial
    from advdex_eval.runner.registry import PolicyContext

    plan, variant = replay_plan(open_store(args.store), None)
    task = plan[0].spec.task
    expert = ScriptedPolicy(PolicyContext("dexh13", (task,), 10.0, 0))
    policy = Takeover(policies(args.ckpt, task), expert, args.kmin, args.kmax)
    args.out.mkdir(parents=True, exist_ok=True)
    config = SimpleNamespace(
        watch_argument=RecordSettings(str(args.out), "glove", "dexh13"), control_hz=10.0, image_size=args.image_size
    )
    watcher = FromSwitch(Recorder(config), policy)
    env = TaskEnv(task, embodiment="dexh13", variant=variant, image_size=args.image_size)
    kept = 0
    for r in range(args.rounds):
        policy.round = r
        for trial in plan:
            number = 1000 * (r + 1) + trial.number  # file names apart from the originals'
            watcher.begin(Trial(number, number, trial.spec))
            record = run_trial(env, policy, Trial(number, number, trial.spec), replan=STEP, watch=watcher)
            kept += "file" in watcher.recorder.finish(record)
            print(f"round {r} episode {trial.number} k={policy.k} {record['status']}", flush=True)
    env.close()
    print(f"kept {kept} of {args.rounds * len(plan)} takeovers in {args.out}")


def box_positions(store_url: str) -> list[np.ndarray]:
    """The box's (x, y) in each episode of a store of grasp_single demonstrations, from its initial state."""
    from advdex_common.store import open_store
    from advdex_eval.env import TaskEnv
    from advdex_eval.replay import replay_plan

    plan, variant = replay_plan(open_store(store_url), None)
    env = TaskEnv(plan[0].spec.task, embodiment="dexh13", variant=variant, render=False)
    boxes = []
    for trial in plan:
        env.reset(trial.spec)
        boxes.append(np.asarray(env.info["receptacle"]["pos"], float)[:2])
    env.close()
    return boxes


def oracle_store(args) -> None:
    from advdex_common.store import open_store

    slots = FULL_ORACLE if args.full else ORACLE
    boxes = box_positions(args.store) if args.full else None
    ends = open_store(args.store).episode_ends
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "copy.jaas.zarr"
        shutil.copytree(args.store, copy)
        data = zarr.open_group(str(copy), mode="r+")["data"]
        jaas, mask, pose = data["jaas"][:], data["jaas_mask"][:], data["object_pose"][:]
        for e, (start, end) in enumerate(zip([0, *ends[:-1]], ends, strict=True)):
            jaas[start:end, slots] = oracle_features(pose[start:end], None if boxes is None else boxes[e])
        mask[:, slots] = True
        data["jaas"][:], data["jaas_mask"][:] = jaas, mask
        # merge rewrites the store with its stats recomputed over the new slots
        subprocess.run(["jaas-map", "merge", str(copy), "--out", str(args.out)], check=True, stdout=subprocess.DEVNULL)
    print(args.out)


def oracle_trials(args) -> None:
    from advdex_eval import tasks as registry
    from advdex_eval.env import TaskEnv
    from advdex_eval.runner.execute import run_trial
    from advdex_eval.runner.plan import build_plan

    if args.origins:
        from advdex_common.store import open_store
        from advdex_eval.replay import replay_plan

        plan, variant = replay_plan(open_store(args.origins), args.trials)
    else:
        variant = "default"
        plan = build_plan([args.task], args.trials, lambda t: registry.protocol(t, seed=0, variant=variant))
    policy = Oracle(policies(args.ckpt, args.task), full=args.full)
    env = TaskEnv(args.task, embodiment="dexh13", variant=variant, image_size=args.image_size)
    wins = 0
    for trial in plan:
        record = run_trial(env, policy, trial, replan=STEP)
        wins += record["success"]
        print(trial.number, record["status"], record["reason"] or "", flush=True)
    env.close()
    print(f"success {wins}/{len(plan)}")


PERTURBATIONS = [("as recorded", {})]
PERTURBATIONS += [(f"fingers {a:.0%} less closed", {"open": a}) for a in (0.1, 0.2, 0.3)]
PERTURBATIONS += [(f"wrist offset {d * 100:g} cm", {"offset": d}) for d in (0.005, 0.01, 0.02)]
PERTURBATIONS += [(f"wrist noise {s * 100:g} cm per step", {"noise": s}) for s in (0.005, 0.01)]
PERTURBATIONS += [("one-step lag", {"lag": 1})]
SETTLE_STEPS = 40  # control steps the last command is held after the recording ends


def perturbed(commands: np.ndarray, how: dict, rng: np.random.Generator) -> np.ndarray:
    """(T, 38) native DexH13 commands of a right-hand demo (wrist position 0:3, axis-angle 3:6, joints 6:19; the
    left hand's 19 are zeros and stay so) perturbed as ``how`` says."""
    out = commands.astype(np.float64).copy()
    if "open" in how:
        out[:, 6:] = out[0, 6:] + (1 - how["open"]) * (out[:, 6:] - out[0, 6:])
    if "offset" in how:
        angle = rng.uniform(0, 2 * np.pi)
        out[:, 0:3] += how["offset"] * np.array([np.cos(angle), np.sin(angle), 0.0])
    if "noise" in how:
        out[:, 0:3] += rng.normal(0, how["noise"], size=(len(out), 3))
    if "lag" in how:
        out = np.concatenate([out[:1].repeat(how["lag"], 0), out[: -how["lag"]]])
    return out


def perturbed_replay(args) -> None:
    from advdex_eval.env import TaskEnv
    from advdex_eval.tasks import TrialSpec

    files = sorted(args.demos_dir.glob("*.npz"))[: args.demos]
    demos = [np.load(f) for f in files]
    env = TaskEnv(str(demos[0]["task"]), embodiment="dexh13", variant=str(demos[0]["variant"]), render=False)
    for name, how in PERTURBATIONS:
        wins = 0
        for k, demo in enumerate(demos):
            env.reset(
                TrialSpec(str(demo["task"]), int(demo["region"]), int(demo["episode_seed"]), str(demo["variant"]))
            )
            commands = perturbed(demo["action"], how, np.random.default_rng(k))
            success = False
            for row in [*commands, *[commands[-1]] * SETTLE_STEPS]:
                env.step(row)
                success = env.success()[0]
                if success:
                    break
            wins += success
        print(f"{name}: {wins}/{len(demos)}", flush=True)
    env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    p = commands.add_parser("takeover")
    p.add_argument("ckpt"), p.add_argument("store"), p.add_argument("out", type=Path)
    p.add_argument("--rounds", type=int, default=1)
    p.add_argument("--kmin", type=int, default=5)
    p.add_argument("--kmax", type=int, default=50)
    p.add_argument("--image-size", type=int, default=48)
    p = commands.add_parser("perturbed-replay")
    p.add_argument("demos_dir", type=Path)
    p.add_argument("--demos", type=int, default=10)
    p = commands.add_parser("oracle-store")
    p.add_argument("store"), p.add_argument("out", type=Path)
    p.add_argument("--full", action="store_true", help="also the target's yaw and the box's position")
    p = commands.add_parser("oracle-trials")
    p.add_argument("ckpt")
    p.add_argument("--full", action="store_true", help="a checkpoint trained on an oracle-store --full store")
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--origins", help="a store: its episodes' initial states instead of the protocol")
    p.add_argument("--task", default="grasp_single")
    p.add_argument("--image-size", type=int, default=48)
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    modes = {
        "takeover": takeover,
        "perturbed-replay": perturbed_replay,
        "oracle-store": oracle_store,
        "oracle-trials": oracle_trials,
    }
    modes[args.command](args)


if __name__ == "__main__":
    main()
