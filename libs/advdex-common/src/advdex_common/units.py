"""The plausible range of positions in metres, shared by every reader's units guard."""

from __future__ import annotations

import numpy as np

# Nothing a hand or an object does in a demonstration is farther than this from its frame's origin; a position
# beyond it is in other units (millimetres make a 0.3 m reach 300 "m").
MAX_TRANSLATION_M = 5.0


def first_too_far(positions: np.ndarray) -> tuple[int, float] | None:
    """(row, distance) of the first (..., 3) position farther than MAX_TRANSLATION_M, or None."""
    positions = np.asarray(positions, np.float64).reshape(len(positions), -1, 3)
    distance = np.linalg.norm(positions, axis=-1).max(axis=1)
    far = distance > MAX_TRANSLATION_M
    if not far.any():
        return None
    row = int(np.argmax(far))
    return row, float(distance[row])
