"""The table and the workspace regions on it, with collision-free placement (docs/tasks.md).

World frame: z up, table top at z = 0, the hand starts above the near edge of the table and faces +x; +y is the
hand's left. The workspace in front of it is split into 4 regions (quadrants): region = 2 * depth + side, depth 0
near / 1 far (x), side 0 right / 1 left (y).
"""

from __future__ import annotations

import numpy as np

N_REGIONS = 4
WORKSPACE = (np.array([0.0, -0.22]), np.array([0.36, 0.22]))  # xy bounds of the 4 regions
TABLE = (np.array([-0.30, -0.36]), np.array([0.54, 0.36]))  # xy bounds of the table top


def region_bounds(region: int) -> tuple[np.ndarray, np.ndarray]:
    """xy bounds of a workspace region: 2 * depth + side (depth 0 near, 1 far; side 0 right (-y), 1 left)."""
    lo, hi = WORKSPACE
    half = (hi - lo) / 2
    corner = lo + half * np.array([region // 2, region % 2])
    return corner, corner + half


def region_centre(region: int) -> np.ndarray:
    lo, hi = region_bounds(region)
    return (lo + hi) / 2


class Layout:
    """Places footprints (axis-aligned xy rectangles) on the table without overlaps, drawing from ``rng``."""

    def __init__(self, rng: np.random.Generator, gap: float = 0.01):
        self.rng, self.gap, self.taken = rng, gap, []

    def free(self, centre: np.ndarray, half: np.ndarray) -> bool:
        lo, hi = centre - half, centre + half
        if np.any(lo < TABLE[0] + 0.02) or np.any(hi > TABLE[1] - 0.02):
            return False
        return all(np.any(lo >= t_hi + self.gap) or np.any(hi <= t_lo - self.gap) for t_lo, t_hi in self.taken)

    def reserve(self, centre, half) -> np.ndarray:
        centre, half = np.asarray(centre, float), np.broadcast_to(np.asarray(half, float), 2)
        self.taken.append((centre - half, centre + half))
        return centre

    def sample(self, lo, hi, half, away: tuple | None = None, tries: int = 1000) -> np.ndarray:
        """A centre uniform in [lo, hi] whose footprint (half extents ``half``) is on the table and free, and at
        least ``away[1]`` from the point ``away[0]`` if given."""
        half = np.broadcast_to(np.asarray(half, float), 2)
        for _ in range(tries):
            centre = self.rng.uniform(lo, hi)
            if self.free(centre, half) and (away is None or np.linalg.norm(centre - away[0]) >= away[1]):
                return self.reserve(centre, half)
        raise RuntimeError(f"no free place for a {2 * half} m footprint in {lo}..{hi}")

    def in_region(self, region: int, radius: float, away: tuple | None = None) -> np.ndarray:
        """A centre in ``region`` for an object of footprint ``radius`` (any yaw)."""
        return self.sample(*region_bounds(region), radius, away)

    def near_centre(self, region: int, half, jitter: float = 0.008) -> np.ndarray:
        """A centre within ``jitter`` of the region's centre (fixtures)."""
        centre = region_centre(region)
        return self.sample(centre - jitter, centre + jitter, half)
