"""What every reader produces: native trajectories plus the optional streams a JAAS store keeps."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from advdex_common.embodiments import Embodiment


@dataclass
class SourceEpisode:
    """One episode in its embodiment's native layout, before mapping to JAAS."""

    path: str
    embodiment: Embodiment
    native: np.ndarray  # (T, 2D) [right native, left native]; an absent hand is zeros
    hands: tuple[str, ...]  # the hands present
    instruction: str | None = None
    task: str | None = None
    fps: float | None = None
    image: np.ndarray | None = None  # (T, H, W, 3) uint8
    tactile: np.ndarray | None = None  # (T, K)
    object_points: np.ndarray | None = None  # (P, 3) metres
    object_pose: np.ndarray | None = None  # (T, 7) position + quaternion w-first
    valid: np.ndarray | None = None  # (T,) bool: False = the frame's labels are missing (its JAAS mask all False)
    domain: str | None = None  # the episode's domain label, when the file names one
    origin: str | None = None  # a simulator state the episode starts from (advdex-eval demos); else ``path``
    action: np.ndarray | None = None  # (T, 2D) the native command given at each frame, like ``native`` (robots)
    hand_valid: dict[str, np.ndarray] | None = None  # side -> (T,) bool: False = that hand was not seen then
    notes: tuple[str, ...] = ()  # what the reader left out or assumed, for the store's provenance notes
    j0_from_file: tuple[str, ...] = ()  # MANO sides whose wrist joint J0 the file gave, in the file's length units
