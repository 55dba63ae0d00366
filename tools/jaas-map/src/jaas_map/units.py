"""``--scale`` and the units guard: every reader's episode passes through ``in_metres`` before it is mapped, so
one place converts lengths to metres and refuses what is still out of range (docs/jaas-map.md, "Units")."""

from __future__ import annotations

import dataclasses

import numpy as np

from advdex_common import jaas
from advdex_common.embodiments import Mano
from advdex_common.errors import InputError
from advdex_common.units import MAX_TRANSLATION_M, first_too_far
from jaas_map.readers.source import SourceEpisode

HINT = "if the file is in millimetres, pass --scale 0.001 (centimetres: --scale 0.01)"


def in_metres(source: SourceEpisode, scale: float = 1.0) -> SourceEpisode:
    """``source`` with every length (wrist positions of native and action, MANO's wrist joint when the file gave
    it, object pose positions and points) multiplied by ``scale``; InputError when one is still farther than
    MAX_TRANSLATION_M from the origin."""
    if scale != 1.0:
        source = _scaled(source, scale)
    width = source.embodiment.native_dim
    for k, side in enumerate(jaas.HANDS):
        if side not in source.hands:
            continue
        columns = slice(k * width, k * width + 3)  # every native layout starts a hand with its wrist position
        _guard(source.path, f"{side} wrist position", source.native[:, columns])
        if source.action is not None:
            _guard(source.path, f"{side} commanded wrist position", source.action[:, columns])
        if isinstance(source.embodiment, Mano):
            _guard(source.path, f"{side} wrist joint j0", source.embodiment.j0[side][None])
    if source.object_pose is not None:
        _guard(source.path, "object_pose position", source.object_pose[:, :3])
    if source.object_points is not None:
        _guard(source.path, "object_points", source.object_points, what="point")
    return source


def _guard(path: str, name: str, positions: np.ndarray, what: str = "frame") -> None:
    far = first_too_far(positions)
    if far is not None:
        row, distance = far
        raise InputError(
            f"{path}: {name} is {distance:.1f} m from the origin at {what} {row}, beyond the {MAX_TRANSLATION_M:g} m "
            f"a demonstration spans; expected metres: {HINT}"
        )


def _scaled(source: SourceEpisode, scale: float) -> SourceEpisode:
    width = source.embodiment.native_dim
    columns = np.zeros(2 * width, bool)
    for k in range(len(jaas.HANDS)):
        columns[k * width : k * width + 3] = True
    factor = np.where(columns, scale, 1.0)
    changes: dict = {"native": source.native * factor}
    if source.action is not None:
        changes["action"] = source.action * factor
    if source.object_pose is not None:
        changes["object_pose"] = np.concatenate([source.object_pose[:, :3] * scale, source.object_pose[:, 3:]], 1)
    if source.object_points is not None:
        changes["object_points"] = source.object_points * scale
    if isinstance(source.embodiment, Mano):
        # the template's and the MANO model's J0 are in metres; one the file gave (``j0``, ``joints``) in its units
        changes["embodiment"] = Mano(
            {side: j0 * scale if side in source.j0_from_file else j0 for side, j0 in source.embodiment.j0.items()}
        )
    return dataclasses.replace(source, **changes)
