"""The reference learners of the learning curve (bench/bench_learning.py --demos), bench code, not the product:

- ``oracle-mlp``: a deterministic MLP (4 x 512, GELU) from the state input (normalised state and mask) to the
  relative chunk, trained by L2 on the product's windows, relative stats and active slots. Trained on a store
  from ``bench/diag_closed_loop.py oracle-store --full`` (the target's position and yaw and the box's position in
  the free left-hand slots), run in trials with the same facts from the simulator: the motion alone, no vision.
- ``regression``: the product's default backbone (the cnn keypoints and the fusion block of advdex_policy) with
  the same MLP head on [z_t, state input] instead of the DiT and its diffusion objective: the same windows,
  augmentation, optimiser and budget as the default recipe. It tells the objective from the data.

    python bench/reference_learners.py train LEARNER STORE OUT --steps N [--batch 64]
    python bench/reference_learners.py predict OUT STORE PRED --every 5      # a prediction store for hand-metrics
    python bench/reference_learners.py trials OUT --trials 20 --replan 16 --json RESULT.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

sys.path.insert(0, str(Path(__file__).parent))
from diag_closed_loop import Oracle  # noqa: E402 (a bench script beside this one)

from advdex_common.jaas import JAAS_DIM  # noqa: E402
from advdex_policy import AdvDexPolicy, PolicyConfig  # noqa: E402
from advdex_policy.device import autocast_dtype  # noqa: E402
from advdex_train.config import MixtureEntry, TrainConfig  # noqa: E402
from advdex_train.data import StepBatches  # noqa: E402
from advdex_train.mixture import open_mixture  # noqa: E402
from advdex_train.optim import build_scheduler  # noqa: E402

LEARNERS = ("oracle-mlp", "regression")
WIDTH, DEPTH = 512, 4


class Regressor(nn.Module):
    """A deterministic chunk regressor on the product's normaliser (and, with ``image``, its backbone)."""

    def __init__(self, learner: str, stats: dict, domains: list[str], image_size: int):
        super().__init__()
        self.learner = learner
        # the product's model supplies the normaliser and the backbone; its DiT and discriminator are not used
        self.policy = AdvDexPolicy(PolicyConfig(image_size=image_size, n_domains=len(domains)), stats, domains)
        width = 2 * JAAS_DIM + (self.policy.cognition_dim if learner == "regression" else 0)
        layers: list[nn.Module] = []
        for _ in range(DEPTH):
            layers += [nn.Linear(width, WIDTH), nn.GELU()]
            width = WIDTH
        self.head = nn.Sequential(*layers, nn.Linear(WIDTH, self.policy.config.horizon * JAAS_DIM))

    def forward(self, images, instructions, state, state_mask) -> torch.Tensor:
        """The normalised relative chunk (B, H, 108)."""
        x = self.policy.state_input(state, state_mask)
        if self.learner == "regression":
            x = torch.cat([self.policy.encode(images, instructions), x], dim=-1)
        return self.head(x).view(len(x), self.policy.config.horizon, JAAS_DIM)

    def loss(self, batch: dict) -> torch.Tensor:
        """L2 over the active slots, as the product's losses() count them."""
        normalizer = self.policy.normalizer
        active = batch["action_mask"].bool() & ~batch["is_pad"].bool()[..., None] & normalizer.observed
        active &= batch["state_mask"].bool()[:, None]
        target = torch.where(active, normalizer.encode_chunk(batch["action"], batch["state"]), 0)
        pred = self(batch["image"], batch["instruction"], batch["state"], batch["state_mask"])
        return torch.where(active, (pred.float() - target) ** 2, 0).sum() / active.sum().clamp_min(1)

    @torch.inference_mode()
    def chunk(self, images, instructions, state, state_mask) -> tuple[torch.Tensor, torch.Tensor]:
        """JAAS chunks (B, H, 108), 0 outside the mask, and the mask (B, 108)."""
        mask = self.policy.action_mask(state_mask, state_mask)
        x = self.policy.normalizer.decode_chunk(self(images, instructions, state, state_mask), state)
        return torch.where(mask[:, None], x, 0), mask


def train(args) -> None:
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads or torch.get_num_threads())
    cfg = TrainConfig(steps=args.steps, batch=args.batch, workers=0)
    mixture = open_mixture(
        [MixtureEntry(args.store)],
        horizon=PolicyConfig().horizon,
        val_fraction=cfg.val_fraction,
        seed=args.seed,
        keep_domain=lambda _: True,
        needs_images=args.learner == "regression",
        image_memory_bytes=int(cfg.image_memory_gb * 1e9),
    )
    model = Regressor(args.learner, mixture.stats, mixture.domains, args.image_size)
    params = [p for p in model.parameters() if p.requires_grad]
    optimizer = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    scheduler = build_scheduler(optimizer, cfg)
    batches = StepBatches(
        mixture, batch=cfg.batch, image_size=args.image_size, seed=args.seed, rank=0, augment=cfg.augment
    )
    dtype = autocast_dtype(cfg.precision, torch.device("cpu"))
    start, losses = time.perf_counter(), []
    for step in range(cfg.steps):
        with torch.autocast("cpu", dtype=dtype, enabled=dtype is not None):
            loss = model.loss(batches[step])
        loss.backward()
        torch.nn.utils.clip_grad_norm_(params, cfg.grad_clip)
        optimizer.step()
        scheduler.step()
        optimizer.zero_grad(set_to_none=True)
        losses.append(float(loss.detach()))
    args.out.mkdir(parents=True, exist_ok=True)
    record = {
        "learner": args.learner,
        "store": os.path.abspath(args.store),
        "image_size": args.image_size,
        "stats": mixture.stats,
        "domains": mixture.domains,
        "steps": cfg.steps,
        "batch": cfg.batch,
        "final_loss": float(np.mean(losses[-50:])),
        "wall_s": round(time.perf_counter() - start, 1),
    }
    torch.save(model.state_dict(), args.out / "model.pt")
    (args.out / "config.json").write_text(json.dumps(record))
    print(args.out)


def load(out: Path) -> Regressor:
    record = json.loads((out / "config.json").read_text())
    model = Regressor(record["learner"], record["stats"], record["domains"], record["image_size"])
    model.load_state_dict(torch.load(out / "model.pt"))
    return model.eval()


def predict(args) -> None:
    """A prediction store of every ``--every``-th frame (hand-metrics scores it beside holding still)."""
    from advdex_common.predictions import write_predictions
    from advdex_common.store import WindowDataset, open_store
    from advdex_eval.predict import sample_frames

    model, store = load(args.model), open_store(args.store)
    windows = WindowDataset(store, horizon=model.policy.config.horizon, images=True)
    pairs = list(zip(*(a.tolist() for a in sample_frames(store.episode_ends, args.every)), strict=True))
    items = [windows.window(e, t) for e, t in pairs]
    pred, masks = [], []
    for k in range(0, len(items), 64):
        part = items[k : k + 64]
        chunk, mask = model.chunk(
            torch.from_numpy(np.stack([i["image"] for i in part])),
            [i["instruction"] for i in part],
            torch.from_numpy(np.stack([i["state"] for i in part])),
            torch.from_numpy(np.stack([i["state_mask"] for i in part])),
        )
        pred.append(chunk.numpy())
        masks.append(mask.numpy())
    mask = np.concatenate(masks)
    truth = np.stack([i["action_mask"] & ~i["is_pad"][:, None] for i in items])
    write_predictions(
        args.pred,
        pred=np.concatenate(pred),
        gt=np.stack([i["action"] for i in items]),
        mask=truth & mask[:, None],
        state=np.stack([i["state"] for i in items]),
        sample_episode=np.array([e for e, _ in pairs]),
        sample_frame=np.array([t for _, t in pairs]),
        source_store=os.path.abspath(args.store),
        checkpoint=os.path.abspath(args.model),
        overwrite=True,
    )
    print(args.pred)


class RegressorPolicy:
    """A trained Regressor behind the runner's Policy interface."""

    needs_image = True

    def __init__(self, model: Regressor):
        self.model, self.instruction = model, ""

    def reset(self, task: str, instruction: str) -> None:
        self.instruction = instruction

    def reseed(self, seed: int) -> None:  # deterministic: nothing to seed
        pass

    def act(self, observation):
        chunk, mask = self.model.chunk(
            torch.from_numpy(np.ascontiguousarray(observation["image"]))[None],
            [observation.get("instruction") or self.instruction],
            torch.as_tensor(np.asarray(observation["state"], np.float32))[None],
            torch.as_tensor(np.asarray(observation["state_mask"], bool))[None],
        )
        return chunk[0].numpy(), mask[0].numpy()


def trials(args) -> None:
    """The protocol's first ``--trials`` grasp_single trials with the DexH13, one process."""
    from advdex_eval import tasks as registry
    from advdex_eval.env import TaskEnv
    from advdex_eval.runner.execute import run_trial
    from advdex_eval.runner.plan import build_plan

    model = load(args.model)
    record = json.loads((args.model / "config.json").read_text())
    policy = RegressorPolicy(model)
    if record["learner"] == "oracle-mlp":
        policy = Oracle(policy, full=True)
    plan = build_plan([args.task], args.trials, lambda t: registry.protocol(t, seed=0, variant="default"))
    env = TaskEnv(args.task, embodiment="dexh13", variant="default", image_size=record["image_size"])
    results = [run_trial(env, policy, trial, replan=args.replan, time_limit_s=args.time_limit) for trial in plan]
    env.close()
    summary = {"successes": sum(r["success"] for r in results), "trials": len(results), "replan": args.replan}
    Path(args.json).write_text(json.dumps({**summary, "records": results}))
    print(json.dumps(summary))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    p = commands.add_parser("train")
    p.add_argument("learner", choices=LEARNERS)
    p.add_argument("store")
    p.add_argument("out", type=Path)
    p.add_argument("--steps", type=int, required=True)
    p.add_argument("--batch", type=int, default=64)
    p.add_argument("--image-size", type=int, default=48)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int)
    p = commands.add_parser("predict")
    p.add_argument("model", type=Path)
    p.add_argument("store")
    p.add_argument("pred")
    p.add_argument("--every", type=int, default=5)
    p = commands.add_parser("trials")
    p.add_argument("model", type=Path)
    p.add_argument("--task", default="grasp_single")
    p.add_argument("--trials", type=int, default=20)
    p.add_argument("--replan", type=int, default=16)
    p.add_argument("--time-limit", type=float, help="seconds per trial, shorter than the task's")
    p.add_argument("--json", required=True)
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    {"train": train, "predict": predict, "trials": trials}[args.command](args)


if __name__ == "__main__":
    main()
