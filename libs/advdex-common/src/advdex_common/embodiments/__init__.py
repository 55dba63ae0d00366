"""Embodiments registered by name: ``mano``, ``dexh13``, ``gripper`` and ``hand:<mapping.yaml>`` (their native
layouts and JAAS slots: docs/embodiments.md)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from advdex_common.embodiments.base import ClipReport, Embodiment
from advdex_common.embodiments.mano import Mano
from advdex_common.embodiments.mapped import MappedHand, load_mapping
from advdex_common.errors import InputError

SHIPPED_HANDS = ("dexh13", "gripper")
NAMES = ("mano", *SHIPPED_HANDS, "hand:<mapping.yaml>")


def shipped_mapping(name: str) -> Path:
    """Path of a mapping file that ships with the toolkit (a template for your own hand)."""
    return Path(str(resources.files("advdex_common") / "data" / "hands" / f"{name}.yaml"))


def get_embodiment(name: str) -> Embodiment:
    """The embodiment registered under ``name``; an unknown name is an InputError listing the valid ones."""
    if name == "mano":
        return Mano()
    if name in SHIPPED_HANDS:
        return load_mapping(shipped_mapping(name))
    if name.startswith("hand:"):
        return load_mapping(name.removeprefix("hand:"))
    raise InputError(f"unknown embodiment {name!r}; expected one of {', '.join(NAMES)}")


__all__ = ["ClipReport", "Embodiment", "Mano", "MappedHand", "get_embodiment", "load_mapping", "shipped_mapping"]
