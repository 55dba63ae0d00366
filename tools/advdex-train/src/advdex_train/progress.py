"""Training progress on stderr: a rich bar with the latest metrics on a terminal, one plain line per logging
step otherwise; nothing with --quiet."""

from __future__ import annotations

import sys

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from advdex_common.cli import stderr

_SHOWN = (
    ("loss_mse", "mse {:.4f}"),
    ("loss_d", "L_D {:.3f}"),
    ("disc_acc", "D acc {:.2f}"),
    ("lambda", "λ {:.3f}"),
    ("lr", "lr {:.1e}"),
    ("grad_norm", "|g| {:.2f}"),
    ("samples_per_s", "{:.0f} samples/s"),
    ("probe_balanced_accuracy", "probe {:.2f}"),
)


def describe(line: dict) -> str:
    """'mse 0.4123  L_D 1.086  D acc 0.52 ...' from a metrics line (fields that are absent or None left out)."""
    return "  ".join(fmt.format(line[key]) for key, fmt in _SHOWN if line.get(key) is not None)


class TrainProgress:
    def __init__(self, total: int, start: int, *, quiet: bool):
        self.quiet, self.total = quiet, total
        self.bar = None
        if not quiet and stderr.is_terminal:
            self.bar = Progress(
                TextColumn("train"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeRemainingColumn(),
                TextColumn("{task.fields[info]}"),
                console=stderr,
            )
            self.task = self.bar.add_task("train", total=total, completed=start, info="")
            self.bar.start()

    def log(self, line: dict) -> None:
        if self.bar is not None:
            self.bar.update(self.task, info=describe(line))
        elif not self.quiet:
            print(f"step {line['step']}/{self.total}  {describe(line)}", file=sys.stderr, flush=True)

    def advance(self, done: int) -> None:
        if self.bar is not None:
            self.bar.update(self.task, completed=done)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.stop()
