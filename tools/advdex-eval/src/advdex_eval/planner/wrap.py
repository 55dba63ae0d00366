"""Each hand's wrap (cylindrical power grasp), found from its own kinematics: the finger postures (in JAAS) at
which the fingers curl round a cylinder lying against the palm, their tips drawn round toward its far side, and
the thumb closes on it from the other side, for a range of radii, with the cylinder's axis in the canonical
wrist frame. The planner takes an upright bottle from the side with it. A hand whose thumb cannot meet the
cylinder among the fingers has no usable wrap and pinches instead: the DexH13's thumb, rooted at the wrist,
touches a 6 cm cylinder 9 cm up its axis from the index finger, past a bottle's shoulder."""

from __future__ import annotations

import functools
from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.optimize import least_squares

from advdex_common import jaas
from advdex_eval.planner.grip import PALM_NORMAL, Posable, cached_solve, grip, palm_depth, pinch_synergy, posture_at

RADII = np.linspace(0.01, 0.05, 9)  # m, the cylinders solved for
REFERENCE = 0.03  # m: the radius solved first, from several starts; the others follow it one by one
STARTS = (-0.03, -0.06, -0.09, -0.12)  # m: the cylinder's starting places along the palm (canonical X)
GAP = 0.002  # m between the palm and the cylinder
FAR_SIDE = np.radians(270)  # the fingertips are drawn round toward this angle (the far side), as far as they go
THUMB_ANGLES = np.radians([-30, -15])  # where the thumb meets the cylinder: beside it, a little past its middle
THUMB_REACH = 0.01  # m the thumb may touch above the highest fingertip (along the axis) and still close the wrap
TOUCH = 0.005  # m: a tip this near the surface touches it
X, Y = np.array([1.0, 0.0, 0.0]), -PALM_NORMAL  # canonical: along the palm (fingers at -X), out of its back


@dataclass(frozen=True)
class Wrap:
    """The wrap of one hand: ``fingers[k]`` (45 JAAS finger slots) holds a cylinder of radius ``radii[k]``
    whose axis runs through ``centres[k]`` along the unit ``axes[k]`` (canonical wrist frame: in the palm's
    plane, toward the thumb's side); ``lowest[k]`` (m, negative) is how far the hand reaches along the axis below
    the centre; ``closes[k]`` whether the thumb meets the cylinder among the fingers (the wrap holds)."""

    embodiment: str
    radii: np.ndarray
    fingers: np.ndarray
    centres: np.ndarray
    axes: np.ndarray
    lowest: np.ndarray
    closes: np.ndarray

    def posture(self, radius: float) -> np.ndarray:
        """The 45 finger slots wrapping ``radius`` (interpolated; clamped at the widest; below the narrowest,
        extrapolated along the closing direction: a squeeze past contact, the joints' limits clip it)."""
        return posture_at(radius, self.radii, self.fingers)

    def nearest(self, radius: float) -> int:
        return int(np.argmin(np.abs(self.radii - radius)))

    def holds(self, radius: float) -> bool:
        """Whether the wrap closes on a cylinder of ``radius`` (within the solved range)."""
        return bool(self.radii[0] <= radius <= self.radii[-1] and self.closes[self.nearest(radius)])

    def frame(self, radius: float) -> np.ndarray:
        """(3, 3) the cylinder's frame in the canonical wrist frame: columns across it (along the palm), out of
        the palm's back, its axis."""
        axis = self.axes[self.nearest(radius)]
        return np.stack([np.cross(Y, axis), Y, axis], axis=1)


@functools.cache
def wrap(embodiment: str) -> Wrap | None:
    """The embodiment's wrap (None for a gripper: one finger opposes the other), solved once and cached."""
    if not grip(embodiment).wraps:
        return None
    return cached_solve("wrap", embodiment, Wrap, solve_wrap)


class HandSurface:
    """Points on a posed hand's finger and thumb collision geoms (capsules sampled along their length) and its
    fingertip sites, with their radii, to measure against a cylinder."""

    def __init__(self, hand: Posable):
        model = hand.model
        colliding = (model.geom_contype | model.geom_conaffinity).astype(bool)
        self.hand, self.root = hand, hand.hand.root
        self.geoms = [g for g in np.where(colliding)[0] if model.geom_bodyid[g] != self.root]
        site = functools.partial(mujoco.mj_name2id, model, mujoco.mjtObj.mjOBJ_SITE)
        self.tips = {f: site(f"{f}_tip") for f in jaas.FINGERS if site(f"{f}_tip") >= 0}
        self.tip_radius = {
            f: float(model.geom_size[np.where(model.geom_bodyid == model.site_bodyid[s])[0], 0].max())
            for f, s in self.tips.items()
        }

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, 3) points on the fingers' and thumb's geoms now and (N,) their radii."""
        model, data = self.hand.model, self.hand.data
        points, radii = [], []
        for g in self.geoms:
            centre, radius = data.geom_xpos[g], model.geom_size[g, 0]
            if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE:
                half = data.geom_xmat[g].reshape(3, 3)[:, 2] * model.geom_size[g, 1]
                points += [centre + s * half for s in np.linspace(-1, 1, 5)]
                radii += [radius] * 5
            else:
                points.append(centre.copy()), radii.append(radius)
        return np.array(points), np.array(radii)


def _cylinder(xc: float, tilt: float, radius: float, palm: float) -> tuple[np.ndarray, np.ndarray]:
    """The axis point and unit axis of a cylinder touching the palm at canonical X ``xc``, tilted ``tilt`` rad
    in the palm's plane from canonical +Z (the thumb's side)."""
    axis = np.array([np.sin(tilt), 0.0, np.cos(tilt)])
    return xc * X + (palm + radius + GAP) * PALM_NORMAL, axis


def polar(points: np.ndarray, centre: np.ndarray, axis: np.ndarray):
    """Distance from the axis, angle about it (0 along the palm toward the wrist, 90 deg at the palm) and height
    along it of ``points``."""
    q = np.atleast_2d(points) - centre
    u, w = q @ np.cross(Y, axis), q @ Y
    return np.hypot(u, w), np.arctan2(w, u), q @ axis


def solve_wrap(embodiment: str) -> Wrap:
    """The embodiment's wrap, solved (deterministic): over the pinch synergy's values (the four fingers flex
    together, the thumb's nine slots are free) and the cylinder's place and tilt along the palm, no geom inside
    the cylinder, every tip on its surface, the fingertips as far round as they reach, the thumb beside it
    opposite them at the fingers' height."""
    hand = Posable(embodiment)
    surface = HandSurface(hand)
    matrix, lower, upper, seed = pinch_synergy()
    palm = palm_depth(hand)

    def residuals(x, radius):
        v, xc, tilt = x[:-2], x[-2], x[-1]
        hand.tips(matrix @ v)
        centre, axis = _cylinder(xc, tilt, radius, palm)
        points, radii = surface.points()
        r = [40 * np.minimum(polar(points, centre, axis)[0] - radius - radii, 0.0)]
        heights = {}
        for finger, site in surface.tips.items():
            (rho,), (angle,), (heights[finger],) = polar(hand.data.site_xpos[site], centre, axis)
            touch = 10 * (rho - radius - surface.tip_radius[finger])
            if finger == "thumb":
                low, high = THUMB_ANGLES
                r.append([touch, 3 * (max(0.0, angle - high) + min(0.0, angle - low))])
            else:
                r.append([touch, 0.5 * (angle % (2 * np.pi) - FAR_SIDE)])
        top = max(h for f, h in heights.items() if f != "thumb")
        r += [[5 * max(0.0, heights["thumb"] - top - THUMB_REACH)], 0.02 * (v - seed)]
        return np.concatenate(r)

    lo, hi = np.r_[lower, -0.15, -0.6], np.r_[upper, 0.0, 0.6]

    def solve(radius, start):
        return least_squares(
            residuals, np.clip(start, lo, hi), bounds=(lo, hi), args=(radius,), diff_step=1e-3, ftol=1e-6, xtol=1e-6
        )

    widest = np.linalg.pinv(matrix) @ grip(embodiment).fingers[-1]  # the pinch's thumb, opposed
    starts = [np.r_[thumb, xc, 0.0] for thumb in (seed, widest) for xc in STARTS]
    first = min((solve(REFERENCE, s) for s in starts), key=lambda result: result.cost).x
    k0 = int(np.argmin(np.abs(RADII - REFERENCE)))
    solved = {k0: first}
    for order in (range(k0 + 1, len(RADII)), range(k0 - 1, -1, -1)):
        x = first
        for k in order:
            solved[k] = x = solve(RADII[k], x).x
    fingers, centres, axes, lowest, closes = [], [], [], [], []
    thumb = list(surface.tips).index("thumb")
    for k, radius in enumerate(RADII):
        x = solved[k]
        centre, axis = _cylinder(x[-2], x[-1], radius, palm)
        palm_low = -palm_depth(hand, -axis) - centre @ axis  # the palm's lowest reach (poses the hand at rest)
        fingers.append(matrix @ x[:-2])
        hand.tips(fingers[-1])
        points, radii = surface.points()
        lowest.append(min(palm_low, float(np.min((points - centre) @ axis - radii))))
        rho, _, height = polar(hand.data.site_xpos[list(surface.tips.values())], centre, axis)
        touches = rho[thumb] - radius - surface.tip_radius["thumb"] < TOUCH
        closes.append(bool(touches and height[thumb] <= np.delete(height, thumb).max() + THUMB_REACH + TOUCH))
        centres.append(centre), axes.append(axis)
    return Wrap(
        embodiment,
        RADII.copy(),
        np.array(fingers),
        np.array(centres),
        np.array(axes),
        np.array(lowest),
        np.array(closes),
    )
