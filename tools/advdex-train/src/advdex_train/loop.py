"""The training loop: model, optimiser and data from a resolved Run; steps with gradient clipping, EMA, the DANN
lambda schedule and inverse-frequency domain weights; logging, evaluation (probe), checkpoints, signals, NaN stop.

Step k of rank r is a pure function of the weights, the optimiser state and (seed, r, k): its batch comes from
``data.StepBatches`` and torch's generator is reseeded from (seed, r, k) before the step (diffusion noise and
timesteps, classifier-free-guidance dropout), so ``--resume`` continues exactly."""

from __future__ import annotations

import math
import os
import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.nn.parallel import DistributedDataParallel

from advdex_common.cli import note
from advdex_common.errors import InputError
from advdex_policy import AdvDexPolicy, PolicyConfig, dann_lambda, load_checkpoint
from advdex_policy.device import autocast_dtype
from advdex_train import checkpointing, distributed
from advdex_train.config import MixtureEntry, TrainConfig
from advdex_train.data import StepBatches, draw, loader, read_windows
from advdex_train.diagnostics import linear_probe
from advdex_train.mixture import Mixture, open_mixture
from advdex_train.optim import Ema, build_optimizer, build_scheduler
from advdex_train.progress import TrainProgress
from advdex_train.recipes import Recipe

PROBE_STREAM = 1 << 30  # the probe windows' random stream, apart from every rank's batch stream
# PolicyConfig fields that --init may change: the sampler, guidance and the domain head
NON_ARCHITECTURE = {"sample_steps", "sample_clip", "cfg_scale", "cfg_dropout", "n_domains"}


@dataclass
class Run:
    """One training run as the command line resolved it."""

    recipe: Recipe
    train: TrainConfig
    policy: dict  # PolicyConfig overrides: the recipe's, then --set policy.*
    mixture: list[MixtureEntry]
    out: Path
    init: str | None = None
    resume: str | None = None
    quiet: bool = False
    extra: dict = field(default_factory=dict)  # more provenance for config.json


@dataclass(frozen=True)
class Outcome:
    checkpoint: Path
    step: int
    interrupted: bool
    main: bool  # rank 0 (the process that wrote the checkpoint)


class Diverged(RuntimeError):
    """The loss or gradient norm became NaN or infinite; training stopped before applying that step."""

    def __init__(self, step: int, checkpoint: Path | None, saved_step: int | None):
        kept = f"the last good checkpoint is {checkpoint} (step {saved_step})" if checkpoint else "none was saved"
        super().__init__(f"the loss became NaN or infinite at step {step}; training stopped, {kept}")


def train(run: Run) -> Outcome:
    """Train (in every process of a torchrun job) and return the final or interrupted checkpoint."""
    info = distributed.setup(run.train.device)
    previous = torch.get_num_threads()
    torch.set_num_threads(distributed.threads(run.train.threads))  # this process's share of the cores
    try:
        return Trainer(run, info).fit()
    finally:
        torch.set_num_threads(previous)  # an in-process caller (a test, a notebook) keeps its own
        distributed.teardown(info)


def step_seed(seed: int, rank: int, step: int) -> int:
    return int(np.random.SeedSequence([seed, rank, step, 1]).generate_state(1, np.uint64)[0] >> 1)


class _Losses(nn.Module):
    """The policy's ``losses`` as ``forward``, so that DistributedDataParallel's hooks see the call."""

    def __init__(self, policy: AdvDexPolicy):
        super().__init__()
        self.policy = policy

    def forward(self, batch: dict, adv_lambda: float, domain_weights: torch.Tensor) -> dict:
        return self.policy.losses(batch, adv_lambda, domain_weights)


class Trainer:
    def __init__(self, run: Run, info: distributed.Dist):
        self.run, self.info = run, info
        resumed = checkpointing.read_state(run.resume) if run.resume else None
        cfg = self.cfg = run.train
        if cfg.batch % info.world:
            raise InputError(f"--batch {cfg.batch} must be a multiple of the number of processes ({info.world})")
        if cfg.deterministic:
            os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")  # what deterministic cuBLAS requires
            torch.use_deterministic_algorithms(True)
        torch.manual_seed(cfg.seed)
        quiet = run.quiet or not info.main
        init = load_checkpoint(run.init, use_ema=True) if run.init else None
        policy = resumed.config["policy"] if resumed else _policy_dict(run, init)
        keep = run.recipe.pretrain_filter if cfg.stage == "pretrain" else (lambda _: True)
        self.mixture: Mixture = open_mixture(
            run.mixture,
            horizon=policy["horizon"],
            history=policy.get("state_history", 1),
            val_fraction=cfg.val_fraction,
            seed=cfg.seed,
            keep_domain=keep,
            needs_images=True,
            image_memory_bytes=int(cfg.image_memory_gb * 1e9),
            quiet=quiet,
        )
        config = PolicyConfig.from_dict({**policy, "n_domains": len(self.mixture.domains)})
        if resumed:
            model = resumed.model
            if model.domains != self.mixture.domains:
                raise InputError(
                    f"--resume {run.resume}: the stores now give domains {self.mixture.domains}, "
                    f"the checkpoint was trained on {model.domains}"
                )
        else:
            model = AdvDexPolicy(config, self.mixture.stats, self.mixture.domains)
            if init is not None:
                _transfer(init, model, run.init, quiet)
        self.model = model.to(info.device)
        if cfg.compile:
            self.model.compile_parts()
        self.optimizer = build_optimizer(self.model, cfg)
        self.scheduler = build_scheduler(self.optimizer, cfg)
        self.ema = Ema(self.model, cfg.ema_decay, resumed.ema if resumed else None) if info.main else None
        self.step = 0
        if resumed:
            self.step = checkpointing.restore_optimizer(resumed, self.optimizer, self.scheduler)
            if resumed.state["world_size"] != info.world:
                note(
                    f"note: the checkpoint was trained by {resumed.state['world_size']} processes, this run has "
                    f"{info.world}: the data order continues differently",
                    quiet=quiet,
                )
        # condition dropout (classifier-free guidance) and hf backbones can leave parameters unused in a step
        unused = config.cfg_dropout > 0 or config.backbone.startswith("hf:")
        self.module = (
            DistributedDataParallel(_Losses(self.model), find_unused_parameters=unused)
            if info.active
            else _Losses(self.model)
        )
        weights = self.mixture.domain_weights()
        self.domain_weights = weights.to(info.device)
        self.batches = StepBatches(
            self.mixture,
            batch=cfg.batch // info.world,
            image_size=config.image_size,
            seed=cfg.seed,
            rank=info.rank,
            augment=cfg.augment,
        )
        rng = np.random.default_rng([cfg.seed, PROBE_STREAM])
        self.probe_picks = {split: draw(self.mixture, cfg.probe_windows, rng, split) for split in ("train", "val")}
        self.autocast = autocast_dtype(cfg.precision, info.device)
        self.out = run.out
        self.metrics = checkpointing.MetricsLog(self.out, resumed.metrics if resumed else None) if info.main else None
        self.saved_step: int | None = self.step if resumed else None
        self.quiet = quiet
        self._stop = False
        shares = ", ".join(f"{d} x{w:.2f}" for d, w in zip(self.mixture.domains, weights.tolist(), strict=True))
        size = sum(p.numel() for p in self.model.parameters()) / 1e6
        note(
            f"advdex-train: recipe {run.recipe.name}, stage {cfg.stage}, {len(self.mixture.sources)} stores, "
            f"domains {shares} (discriminator weights), {size:.2f}M parameters, {info.world} x {info.device}, "
            f"{'fp32' if self.autocast is None else 'bf16 autocast'}, {torch.get_num_threads()} threads, from step "
            f"{self.step}",
            quiet=quiet,
        )

    # ---- the loop -------------------------------------------------------------------------------------------

    def fit(self) -> Outcome:
        cfg, info = self.cfg, self.info
        handlers = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        progress = TrainProgress(cfg.steps, self.step, quiet=self.quiet)
        window: list[dict] = []
        try:
            batches = loader(self.batches, self.step, cfg.steps, cfg.workers, pin_memory=info.device.type == "cuda")
            end = time.perf_counter()
            for step, batch in zip(range(self.step, cfg.steps), batches, strict=False):
                record = {"data_wait_s": time.perf_counter() - end, **self._train_step(step, batch)}
                stop, bad = distributed.all_max(info, [float(self._stop), float(not record["finite"])])
                if bad:
                    raise Diverged(step + 1, self.out if self.saved_step is not None else None, self.saved_step)
                self.optimizer.step()
                self.scheduler.step()
                self.optimizer.zero_grad(set_to_none=True)
                if self.ema:
                    self.ema.update(step)
                self.step = done = step + 1
                window.append({**record, "step_s": time.perf_counter() - end})
                if done % cfg.log_every == 0 or done % cfg.eval_every == 0 or done == cfg.steps:
                    line = self._summary(window)
                    window = []
                    if done % cfg.eval_every == 0 or done == cfg.steps:
                        line.update(self._evaluate())
                    if info.main:
                        self.metrics.append(line)
                        progress.log(line)
                progress.advance(done)
                if done % cfg.save_every == 0 or done == cfg.steps or stop:
                    self._save()
                if stop:
                    break
                end = time.perf_counter()
        finally:
            progress.close()
            for s, h in handlers.items():
                signal.signal(s, h)
        if self.metrics and self.step == cfg.steps:
            self.metrics.close()
        return Outcome(self.out, self.step, self.step < cfg.steps, info.main)

    def _on_signal(self, signum, frame) -> None:
        if self._stop:  # a second signal: stop at once
            raise KeyboardInterrupt
        self._stop = True
        note(f"advdex-train: {signal.Signals(signum).name}: saving a checkpoint after this step", quiet=self.quiet)

    def _train_step(self, step: int, batch: dict) -> dict:
        cfg, device = self.cfg, self.info.device
        torch.manual_seed(step_seed(cfg.seed, self.info.rank, step))
        batch = {k: v.to(device, non_blocking=True) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}
        lam = dann_lambda(step / cfg.steps, cfg.adv_weight)
        with self._autocast():
            out = self.module(batch, lam, self.domain_weights)
        out["loss"].backward()
        grad_norm = float(torch.nn.utils.clip_grad_norm_(self.model.parameters(), cfg.grad_clip))
        loss = float(out["loss"].detach())
        return {
            "finite": math.isfinite(loss) and math.isfinite(grad_norm),
            "loss": loss,
            "loss_mse": float(out["loss_mse"]),
            "loss_d": float(out["loss_d"]),
            "disc_acc": float(out["disc_acc"]),
            "disc_balanced_acc": float(out["disc_balanced_acc"]),
            "grad_norm": grad_norm,
            "lambda": lam,
        }

    def _autocast(self) -> torch.autocast:
        return torch.autocast(self.info.device.type, dtype=self.autocast, enabled=self.autocast is not None)

    def _summary(self, window: list[dict]) -> dict:
        """One metrics.jsonl line: means over the steps since the last line (and over ranks), the current lr.
        samples_per_s counts the training steps only (waiting for data included, evaluation and saving not)."""
        keys = ("loss", "loss_mse", "loss_d", "disc_acc", "disc_balanced_acc", "grad_norm", "step_s", "data_wait_s")
        means = dict(
            zip(
                keys,
                distributed.all_mean(self.info, [float(np.mean([r[k] for r in window])) for k in keys]),
                strict=True,
            )
        )
        lrs = {group["name"]: group["lr"] for group in self.optimizer.param_groups}
        return {
            "step": self.step,
            **means,
            "lambda": window[-1]["lambda"],
            "lr": lrs["head"],
            "lr_backbone": lrs["backbone"],
            "samples_per_s": self.cfg.batch / means["step_s"],
            "time": time.time(),
        }

    @torch.no_grad()
    def _evaluate(self) -> dict:
        """On rank 0: a fresh linear probe on frozen z_t of fixed training-episode windows, scored on held-out
        episodes, and the losses and discriminator accuracy on those held-out windows (fixed noise)."""
        if not self.info.main:
            return {}
        model, cfg = self.model, self.cfg
        model.eval()
        found: dict[str, dict] = {}
        with torch.random.fork_rng(devices=[self.info.device] if self.info.device.type == "cuda" else []):
            torch.manual_seed(cfg.seed)
            for split, picks in self.probe_picks.items():
                found[split] = self._encode(picks)
        model.train()
        train, val = found["train"], found["val"]
        if not val["n"]:
            return {"val_loss_mse": None, "val_disc_acc": None, "probe_balanced_accuracy": None}
        probe = linear_probe(train["z"], train["domain"], val["z"], val["domain"], val["group"], cfg.seed)
        return {
            "val_loss_mse": val["loss_mse"],
            "val_disc_acc": val["disc_acc"],
            **(probe.to_metrics() if probe else {"probe_balanced_accuracy": None}),
        }

    def _encode(self, picks: list[tuple[int, np.ndarray]]) -> dict:
        """z_t, domains and mean held-out losses of ``picks``, in batches of at most --batch windows."""
        z, domain, mse, acc = [], [], [], []
        size, step = self.model.config.image_size, self.cfg.batch
        # an episode's id across the mixture: its index after the episodes of the sources before its own
        offsets = np.cumsum([0] + [source.store.n_episodes for source in self.mixture.sources])
        group = [offsets[k] + pairs[:, 0] for k, pairs in picks]
        for k, pairs in picks:
            for start in range(0, len(pairs), step):
                batch = read_windows(self.mixture, [(k, pairs[start : start + step])], size)
                batch = {k: v.to(self.info.device) if isinstance(v, torch.Tensor) else v for k, v in batch.items()}
                with self._autocast():
                    out = self.model.losses(batch, 0.0, self.domain_weights)
                n = len(batch["domain"])
                z.append(out["z"].float().cpu().numpy())
                domain.append(batch["domain"].cpu().numpy())
                mse.append(float(out["loss_mse"]) * n)
                acc.append(float(out["disc_acc"]) * n)
        n = sum(len(d) for d in domain)
        if not n:
            return {"n": 0}
        return {
            "n": n,
            "z": np.concatenate(z),
            "domain": np.concatenate(domain),
            "group": np.concatenate(group),
            "loss_mse": sum(mse) / n,
            "disc_acc": sum(acc) / n,
        }

    def _save(self) -> None:
        if not self.info.main:
            return
        run, cfg = self.run, self.cfg
        extra = {
            "recipe": run.recipe.to_dict(),
            "train": cfg.to_dict(),
            "mixture": [_mixture_record(s) for s in self.mixture.sources],
            "init": run.init,
            "step": self.step,
            "world_size": self.info.world,
            **run.extra,
        }
        checkpointing.write(
            self.out,
            self.model,
            ema=self.ema.state,
            extra_config=extra,
            metrics=self.metrics,
            optimizer=self.optimizer,
            scheduler=self.scheduler,
            step=self.step,
            seed=cfg.seed,
            world=self.info.world,
        )
        self.saved_step = self.step


def _mixture_record(source) -> dict:
    attrs = source.store.attrs
    return {
        "url": source.entry.resolved(),
        "weight": source.entry.weight,
        "jaas_version": attrs["jaas_version"],
        "store_version": attrs["version"],
    }


def _policy_dict(run: Run, init: AdvDexPolicy | None) -> dict:
    """The policy config (as a dict, n_domains still open): defaults, or the --init checkpoint's, updated by the
    recipe's and --set's policy overrides. With --init, an override of an architecture field is an InputError."""
    base = (init.config if init is not None else PolicyConfig()).to_dict()
    unknown = sorted(set(run.policy) - set(base))
    if unknown:
        raise InputError(f"unknown policy setting {unknown[0]!r}; expected one of {', '.join(sorted(base))}")
    if init is not None:
        for key, value in run.policy.items():
            if key not in NON_ARCHITECTURE and value != base[key]:
                raise InputError(
                    f"--init {run.init}: the checkpoint's architecture differs from this run's: {key} is "
                    f"{base[key]!r} there, {value!r} here (recipe {run.recipe.name})"
                )
    return {**base, **run.policy}


def _transfer(source: AdvDexPolicy, model: AdvDexPolicy, where: str, quiet: bool) -> None:
    """Initialise ``model`` from ``source`` (same architecture); the discriminator starts afresh when the domain
    lists differ (its classes would mean other domains)."""
    state = source.state_dict()
    if source.domains != model.domains:
        state = {k: v for k, v in state.items() if not k.startswith("discriminator.")}
        note(
            f"note: --init {where}: domains {source.domains} -> {model.domains}; the discriminator starts afresh",
            quiet=quiet,
        )
    model.load_state_dict(state, strict=False)
