"""Training recipes: typed presets for the paper's model, its ablations (Tables 1-3) and two baselines in the
style of the paper's (our re-implementations of their recipes, not those models)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from advdex_common.errors import InputError

DEFAULT_RECIPE = "ours"


@dataclass(frozen=True)
class Recipe:
    """A named preset: policy and train overrides and, at the pretraining stage, which domains it trains on
    (``domains`` None = every domain of the mixture; ``exclude`` removes some)."""

    name: str
    description: str
    policy: dict = field(default_factory=dict)
    train: dict = field(default_factory=dict)
    domains: tuple[str, ...] | None = None
    exclude: tuple[str, ...] = ()
    from_scratch: bool = False  # refuses --init (and forces the posttrain stage)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> Recipe:
        """The recipe a checkpoint was trained with (its config.json ``recipe``), as it was then."""
        domains = data.get("domains")
        domains = None if domains is None else tuple(domains)
        return cls(**{**data, "domains": domains, "exclude": tuple(data["exclude"])})

    def pretrain_filter(self, domain: str) -> bool:
        """Whether pretraining on this recipe uses episodes of ``domain``."""
        return (self.domains is None or domain in self.domains) and domain not in self.exclude


_DIT_DDPM = {"action_head": "dit", "objective": "ddpm"}

RECIPES = {
    r.name: r
    for r in (
        Recipe(
            "ours",
            "AdvDex: VLM cognition token -> DiT action expert (AdaLN-Zero, DDPM); gradient-reversal domain "
            "discriminator on [z, s] with the DANN schedule; every domain of the mixture",
            policy=_DIT_DDPM,
        ),
        Recipe(
            "no-adv",
            "w/o Adv: as ours with --adv-weight 0 (the discriminator still trains on detached features, as a monitor)",
            policy=_DIT_DDPM,
            train={"adv_weight": 0.0},
        ),
        Recipe(
            "no-omnishare",
            "w/o OmniShare: as ours, pretrained without the glove data (domain human_glove left out)",
            policy=_DIT_DDPM,
            exclude=("human_glove",),
        ),
        Recipe(
            "no-pretrain",
            "w/o Pre-train: as ours, trained only at the posttrain stage from random weights (no --init)",
            policy=_DIT_DDPM,
            train={"stage": "posttrain"},
            from_scratch=True,
        ),
        Recipe(
            "vitra-style",
            "VITRA-style baseline: causal action transformer with the cognition token as prefix, DDPM trained, "
            "DDIM with classifier-free guidance at inference; pretrained on human_video only; no adversary",
            policy={"action_head": "causal", "objective": "ddpm", "cfg_dropout": 0.1, "cfg_scale": 1.5},
            train={"adv_weight": 0.0},
            domains=("human_video",),
        ),
        Recipe(
            "pi05-style",
            "pi0.5-style baseline: flow-matching action expert; pretrained on gripper data only; no adversary",
            policy={"action_head": "dit", "objective": "flow"},
            train={"adv_weight": 0.0},
            domains=("gripper",),
        ),
    )
}


def get_recipe(name: str) -> Recipe:
    if name not in RECIPES:
        raise InputError(f"unknown recipe {name!r}; expected one of {', '.join(RECIPES)} (see advdex-train recipes)")
    return RECIPES[name]
