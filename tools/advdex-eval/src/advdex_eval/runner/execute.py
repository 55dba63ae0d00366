"""One trial: reset the task, then ask the policy for a chunk and execute its first ``replan`` steps through
the embodiment's ``from_jaas``, until the success test passes or the time runs out."""

from __future__ import annotations

import time
import zlib
from collections import Counter
from collections.abc import Callable

import numpy as np

from advdex_common import jaas
from advdex_eval.runner.perturb import Perturbation, Perturber
from advdex_eval.runner.plan import Trial
from advdex_retarget import UNREACHABLE

TIME_EPS = 1e-9
PERTURB_STREAM = zlib.crc32(b"advdex-eval perturbed execution")


def trial_seed(spec) -> int:
    """The policy's seed for one trial, from the trial's seed, region and task (not from the run's order)."""
    entropy = [int(spec.seed), int(spec.region), zlib.crc32(spec.task.encode())]
    return int(np.random.SeedSequence(entropy).generate_state(1)[0])


def trial_fields(trial: Trial) -> dict:
    spec = trial.spec
    return {
        "index": trial.index,
        "task": spec.task,
        "trial": trial.number,
        "region": int(spec.region),
        "seed": int(spec.seed),
        "variant": spec.variant,
    }


def error_record(trial: Trial, reason: str, wall_s: float | None = None) -> dict:
    """The record of a trial that did not finish: a crash, a hang, an exception."""
    return {
        **trial_fields(trial),
        "status": "error",
        "success": False,
        "steps": None,
        "time": None,
        "reason": reason,
        "wall_s": wall_s,
        "clipped_steps": None,
        "clipped_by": None,
        "limit_ratio_max": None,
        "unreachable_frames": None,
        "object_speed_max": None,
        "object_speed_body": None,
        "implausible_speed": None,
    }


def clip_fields(clippings: list) -> dict:
    """A trial's account of the arm's and fingers' limits from its steps' Clippings (``sim.limits``; the runner
    leaves mujoco unimported): the control steps whose command they clipped, those per limit (a step may exceed
    several; limits that clipped none are left out), and the largest requested / allowed ratio of any step and
    limit (over 1: clipped; 0 without steps)."""
    by_limit = Counter(kind for c in clippings for kind, ratio in c._asdict().items() if ratio > 1.0)
    return {
        "clipped_steps": sum(bool(c.clipped) for c in clippings),
        "clipped_by": dict(by_limit),
        "limit_ratio_max": round(float(max((max(c) for c in clippings), default=0.0)), 3),
    }


def checked_action(action) -> tuple[np.ndarray, np.ndarray]:
    """A policy's (chunk, mask) as ((H, 108) float, (H, 108) bool); ValueError naming what is wrong."""
    chunk, mask = action
    chunk = np.asarray(chunk, np.float64)
    if chunk.ndim != 2 or chunk.shape[1] != jaas.JAAS_DIM or len(chunk) == 0:
        raise ValueError(f"the policy's chunk has shape {chunk.shape}, expected (H, {jaas.JAAS_DIM}) with H >= 1")
    mask = np.asarray(mask, bool)
    if mask.shape not in ((jaas.JAAS_DIM,), chunk.shape):
        raise ValueError(f"the policy's mask has shape {mask.shape}, expected ({jaas.JAAS_DIM},) or {chunk.shape}")
    mask = np.broadcast_to(mask, chunk.shape)
    if not np.isfinite(chunk[mask]).all():
        raise ValueError("the policy's chunk has NaN or Inf in active slots")
    if not mask[:, jaas.hand_slice("right")].any(axis=1).all():
        raise ValueError("the policy's mask has no active slot of the right hand")
    return chunk, mask


def run_trial(
    env,
    policy,
    trial: Trial,
    *,
    replan: int,
    time_limit_s: float | None = None,
    watch: Callable[[object], None] | None = None,
    perturb: Perturbation = Perturbation(),
) -> dict:
    """Run one trial on ``env`` (a TaskEnv); ``time_limit_s`` shortens the task's limit; ``watch(env)`` is called
    after the reset and after every control step (to record a video); ``perturb`` executes the policy's commands
    with a drifting offset while ``env.command`` keeps the policy's own (``runner.perturb``). Returns the trial's
    record, with how often the arm's and fingers' limits clipped a command (``env.clipping`` after each step) and
    the objects' largest speed beyond falling (``env.object_speed``)."""
    start = time.perf_counter()
    spec = trial.spec
    observation = env.reset(spec)
    if hasattr(policy, "reseed"):
        policy.reseed(trial_seed(spec))
    if hasattr(policy, "bind_env"):
        policy.bind_env(env)
    policy.reset(spec.task, observation["instruction"])
    observe = getattr(policy, "observe", lambda _: None)
    observe(observation)
    limit = env.time_limit_s if time_limit_s is None else min(time_limit_s, env.time_limit_s)
    hand_dim = env.embodiment.native_dim
    watch = watch or (lambda _: None)
    perturber = Perturber(perturb, trial_seed(spec) ^ PERTURB_STREAM) if perturb.scale > 0 else None

    def over() -> bool:
        return env.done or observation["time"] >= limit - TIME_EPS

    watch(env)
    steps, success, reason, clippings, unreachable = 0, False, None, [], 0
    while not (success or over()):
        chunk, mask = checked_action(policy.act(observation))
        native, report = env.embodiment.from_jaas(chunk[:replan], mask[:replan])
        unreachable += report.summary().get(UNREACHABLE, {}).get("frames", 0)
        executed = native
        if perturber is not None:
            executed, _ = env.embodiment.from_jaas(perturber(chunk[:replan], mask[:replan]), mask[:replan])
        for row, done in zip(native, executed, strict=True):
            observation = env.step(done[:hand_dim], label=row[:hand_dim])
            observe(observation)
            steps += 1
            clippings.append(env.clipping)
            watch(env)
            success, reason = env.success()
            if success or over():
                break
    if not steps:
        success, reason = env.success()
    return {
        **trial_fields(trial),
        "status": "success" if success else "failure",
        "success": bool(success),
        "steps": steps,
        "time": round(float(observation["time"]), 6),
        "reason": None if success else reason,
        "wall_s": round(time.perf_counter() - start, 3),
        **clip_fields(clippings),
        "unreachable_frames": unreachable,
        **env.object_speed.fields(),
    }
