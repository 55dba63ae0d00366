"""Episode origins (``meta/episode_origin``): the input file an episode came from, or the simulated initial state
of a demonstration, ``advdex-eval:task=T,variant=V,region=R,seed=S`` (docs/store.md, "Origins")."""

from __future__ import annotations

from dataclasses import dataclass

SIM_PREFIX = "advdex-eval:"


@dataclass(frozen=True)
class SimOrigin:
    """The reset of a simulated episode: what advdex-eval's TrialSpec holds."""

    task: str
    variant: str
    region: int
    seed: int

    def __str__(self) -> str:
        return f"{SIM_PREFIX}task={self.task},variant={self.variant},region={self.region},seed={self.seed}"

    @classmethod
    def parse(cls, text: str) -> SimOrigin | None:
        """The origin of ``text``, or None when it is not a simulator state (a file path, or empty)."""
        if not text.startswith(SIM_PREFIX):
            return None
        fields = dict(part.partition("=")[::2] for part in text[len(SIM_PREFIX) :].split(","))
        try:
            return cls(fields["task"], fields["variant"], int(fields["region"]), int(fields["seed"]))
        except (KeyError, ValueError):
            return None
