"""hand-metrics: d_h-o, MPJPE, MWTE and PCK-AUC for predicted hand trajectories, beside the hold-still baseline.

``evaluate(source)`` is the API the other tools call; ``hand-metrics`` (``hand_metrics.cli``) is its CLI. The
names below are imported from their modules on first use (PEP 562), so that ``hand-metrics --help``, which
imports this package, loads neither zarr nor scipy.
"""

from __future__ import annotations

import importlib

_MODULES = {
    "HEADLINE": "hand_metrics.metrics",
    "HandKeypoints": "hand_metrics.inputs",
    "evaluate": "hand_metrics.metrics",
    "from_arrays": "hand_metrics.inputs",
    "load": "hand_metrics.inputs",
}

__all__ = sorted(_MODULES)


def __getattr__(name: str):
    if name not in _MODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_MODULES[name]), name)
