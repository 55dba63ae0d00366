"""Each embodiment's pinch grip, found from its own kinematics: finger postures (in JAAS) at which the thumb side
and the finger side of the hand face each other across a given aperture, with the grip's centre and axis in the
canonical wrist frame. The planner closes a grip by moving between these postures, whatever the hand is."""

from __future__ import annotations

import functools
import hashlib
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import mujoco
import numpy as np
from scipy.optimize import least_squares

from advdex_common import jaas
from advdex_common.cli import note
from advdex_common.embodiments import shipped_mapping
from advdex_common.embodiments.base import wrist_to_jaas
from advdex_common.files import write_npz
from advdex_common.kinematics import JOINT_RANGES
from advdex_eval.sim import HandModel, hand_spec

# The fingertip sites on each side of the pinch; the first group is the thumb's side.
OPPOSITION = {
    "dexh13": (("thumb_tip",), ("index_tip", "middle_tip", "ring_tip")),
    "mano": (("thumb_tip",), ("index_tip", "middle_tip", "ring_tip")),
    "gripper": (("finger_b_tip",), ("finger_a_tip",)),
}
THUMB = slice(jaas.joint_index("thumb.cmc") * 3, (jaas.joint_index("thumb.ip") + 1) * 3)  # its 9 finger slots
PALM_NORMAL = np.array([0.0, -1.0, 0.0])  # canonical wrist frame: the palm faces -Y (every embodiment's JAAS)
APERTURES = np.linspace(0.0, 0.10, 11)  # metres between the two sides' tips, the grips solved for
SPHERE_CELL = 0.005  # m: the half-width of a box's cells in its cover of spheres at most (it stands 0.73x out)
WIDEST = 0.085  # m: the free solve's aperture (the widest objects are 8 cm); the others keep its centre and axis


def posture_at(x: float, xs: np.ndarray, postures: np.ndarray) -> np.ndarray:
    """The row of ``postures`` (one per ``xs``, increasing) at ``x``: interpolated, clamped above the last, and
    below the first extrapolated along the first segment (a squeeze past contact, the joints' limits clip it)."""
    if x < xs[0]:
        return postures[0] + (x - xs[0]) * (postures[1] - postures[0]) / (xs[1] - xs[0])
    return np.array([np.interp(x, xs, postures[:, k]) for k in range(postures.shape[1])])


@dataclass(frozen=True)
class Grip:
    """Postures of one embodiment's pinch: ``fingers[k]`` (45 JAAS finger slots) opens the tips ``apertures[k]``
    apart (the aperture the hand reaches: a gripper stops at its stroke) with the grip's ``centre`` and unit
    ``axis`` (thumb side -> finger side) fixed in the canonical wrist frame; ``approach`` is the unit direction
    from the centre away from the wrist, perpendicular to the axis (a grip is lowered onto an object along it)."""

    embodiment: str
    apertures: np.ndarray
    fingers: np.ndarray
    centre: np.ndarray
    axis: np.ndarray
    approach: np.ndarray
    open_fingers: np.ndarray  # the JAAS rest (flat hand, open jaw)
    reach: float = 0.0  # m from the palm (the root body's geoms) to the centre along the approach
    squeeze: float = 0.04  # m the grip closes past an object's width: more for softer finger servos
    midpoints: np.ndarray | None = None  # (A, 3) the tips' midpoint at each aperture (drifts from centre)
    depths: np.ndarray | None = None  # (A,) m the hand's collision geoms reach past the midpoint along the approach
    # (A, S, 4) spheres (centre, radius) covering the digits' collision geoms at each aperture (not the palm's: a
    # grasp keeps the palm over the object's top, and it grazes a rim at that height where a finger snags on it)
    spheres: np.ndarray | None = None

    def posture(self, aperture: float) -> np.ndarray:
        """The 45 finger slots opening the grip ``aperture`` metres (interpolated; clamped at the widest; below the
        narrowest, extrapolated along the closing direction: a squeeze past contact, the joints' limits clip it)."""
        return posture_at(aperture, self.apertures, self.fingers)

    def centre_at(self, aperture: float | None) -> np.ndarray:
        """Where the tips' midpoint is at ``aperture`` (canonical wrist frame; clamped to the solved range): the
        point to put on an object, so that closing the grip does not push it (the DexH13's drifts 2.5 cm)."""
        if aperture is None or self.midpoints is None:
            return self.centre
        return np.array([np.interp(aperture, self.apertures, self.midpoints[:, k]) for k in range(3)])

    def depth_at(self, aperture: float) -> float:
        """How far past the tips' midpoint, along the approach, the hand reaches at ``aperture`` (clamped to the
        solved range): a grip centre this high over a table keeps the fingers off it."""
        return float(np.interp(aperture, self.apertures, self.depths))

    def spheres_at(self, aperture: float) -> np.ndarray:
        """(S, 4) spheres (centre in the canonical wrist frame, radius) covering the digits' collision geoms in the
        posture opening ``aperture`` (interpolated between the solved ones, clamped to their range)."""
        k = int(np.clip(np.searchsorted(self.apertures, aperture), 1, len(self.apertures) - 1))
        low, high = self.apertures[k - 1], self.apertures[k]
        share = float(np.clip((aperture - low) / (high - low), 0.0, 1.0))
        return (1 - share) * self.spheres[k - 1] + share * self.spheres[k]

    def thumb_opposed(self) -> np.ndarray:
        """The open hand with the thumb opposed as in the widest grip: a power grasp from above comes down
        like this, so that closing moves the thumb along the grip's axis, not in from the side."""
        fingers = self.open_fingers.copy()
        fingers[THUMB] = self.fingers[-1][THUMB]
        return fingers

    @property
    def wraps(self) -> bool:
        """Whether several fingers oppose the thumb (a hand, which can wrap an object), not one (a gripper)."""
        return len(OPPOSITION[self.embodiment][1]) > 1

    @property
    def max_aperture(self) -> float:
        return float(self.apertures[-1])

    def frame(self) -> np.ndarray:
        """(3, 3) grip frame in the canonical wrist frame: columns axis, approach x axis, approach."""
        return np.stack([self.axis, np.cross(self.approach, self.axis), self.approach], axis=1)


# The pinch synergy: the JAAS slots the grip moves. The four fingers flex together (one value per joint level,
# the distal joint with the middle one); the thumb's nine slots are free.
FINGER_LEVELS = (("mcp.z",), ("pip.z", "dip.z"))
THUMB_SLOTS = tuple(f"thumb.{joint}.{axis}" for joint in ("cmc", "mcp", "ip") for axis in "xyz")
# m from the palm's underside to the grip centre, so that an object as wide as the grip clears the palm (deeper
# grips held worse; docs/planner.md, "Constants")
CLEARANCE = 0.05
# The solve starts from two thumb postures, the lower cost kept: alongside the palm, and flexed across it
THUMB_OPPOSED = {"thumb.cmc.y": -0.3, "thumb.cmc.z": 1.3, "thumb.mcp.y": -1.3, "thumb.ip.y": -1.0}
THUMB_SEED = {"thumb.cmc.z": 0.5, "thumb.mcp.y": -0.5, "thumb.mcp.z": 0.2, "thumb.ip.y": -0.3, "thumb.ip.z": 0.2}


def pinch_synergy() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(matrix (45, V) from the V synergy values to the finger slots, lower (V,), upper (V,), seed (V,))."""
    columns, lower, upper, seed = [], [], [], []
    for level in FINGER_LEVELS:
        column = np.zeros(45)
        for finger in jaas.FINGERS[1:]:
            for joint_axis in level:
                column[jaas.joint_index(f"{finger}.{joint_axis.split('.')[0]}") * 3 + "xyz".index(joint_axis[-1])] = 1
        columns.append(column)
        lo, hi = JOINT_RANGES[f"index.{level[0].split('.')[0]}"][2]
        lower.append(0.0), upper.append(hi), seed.append(0.3)
    for slot in THUMB_SLOTS:
        column = np.zeros(45)
        joint, axis = slot.rsplit(".", 1)
        column[jaas.joint_index(joint) * 3 + "xyz".index(axis)] = 1
        columns.append(column)
        lo, hi = JOINT_RANGES[joint]["xyz".index(axis)]
        lower.append(lo), upper.append(hi), seed.append(THUMB_SEED.get(slot, 0.0))
    return np.stack(columns, axis=1), np.array(lower), np.array(upper), np.array(seed)


class Posable:
    """A bare hand with its canonical wrist frame at the world origin, posed from JAAS finger slots for forward
    kinematics (through the embodiment's own from_jaas, joint limits included)."""

    def __init__(self, embodiment: str):
        self.model = hand_spec(embodiment).compile()
        self.data = mujoco.MjData(self.model)
        self.hand = HandModel(self.model, embodiment)
        self.jaas = np.zeros(jaas.JAAS_DIM)
        self.jaas[jaas.WRIST] = wrist_to_jaas(np.eye(3), np.zeros(3))
        self.mask = jaas.mask_of("right")
        thumb, fingers = OPPOSITION[embodiment]
        site = functools.partial(mujoco.mj_name2id, self.model, mujoco.mjtObj.mjOBJ_SITE)
        self.sides = ([site(s) for s in thumb], [site(s) for s in fingers])

    def tips(self, fingers: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The mean tip of the thumb's side and of the fingers' side for 45 JAAS finger slots."""
        self.jaas[jaas.FINGER_JOINTS] = fingers
        native, _ = self.hand.embodiment.from_jaas(self.jaas, self.mask)
        self.hand.set_native(self.data, native[: self.hand.embodiment.native_dim])
        mujoco.mj_kinematics(self.model, self.data)
        return tuple(self.data.site_xpos[ids].mean(axis=0) for ids in self.sides)


def palm_depth(hand: Posable, direction: np.ndarray = PALM_NORMAL) -> float:
    """How far the root body's (the palm's) collision geoms reach along ``direction`` at rest, from the
    canonical wrist: what a grip centre must clear to hold an object under the palm."""
    hand.tips(np.zeros(45))
    return max(0.0, geom_reach(hand, direction, hand.model.geom_bodyid == hand.hand.root))


def geom_reach(hand: Posable, direction: np.ndarray, geoms: np.ndarray | bool = True) -> float:
    """How far the collision geoms (of those flagged in ``geoms``) reach along ``direction`` from the canonical
    wrist, in the posture the hand was last put in."""
    model, data = hand.model, hand.data
    depth = -np.inf
    for g in np.where(geoms & (model.geom_contype | model.geom_conaffinity).astype(bool))[0]:
        n = data.geom_xmat[g].reshape(3, 3).T @ direction  # the direction in the geom's frame
        size, kind = model.geom_size[g], mujoco.mjtGeom(model.geom_type[g])
        if kind == mujoco.mjtGeom.mjGEOM_BOX:
            reach = np.abs(n) @ size
        elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            reach = abs(n[2]) * size[1] + size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
            reach = abs(n[2]) * size[1] + np.sqrt(max(0.0, 1.0 - n[2] ** 2)) * size[0]
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            reach = size[0]
        else:
            reach = model.geom_rbound[g]
        depth = max(depth, float(data.geom_xpos[g] @ direction + reach))
    return depth


def geom_spheres(hand: Posable, geoms: np.ndarray | bool = True) -> np.ndarray:
    """(S, 4) spheres (centre, radius) covering the collision geoms (of those flagged in ``geoms``) in the posture
    the hand was last put in, from the canonical wrist: a capsule or cylinder as spheres along its axis at most
    half its radius apart, reaching its surface between them (a cylinder's stand out past its flat ends by its
    radius); a box as a grid of cells, each in the sphere through its corners; a sphere as itself; anything else
    as its bounding sphere."""
    model, data = hand.model, hand.data
    found = []
    for g in np.where(geoms & (model.geom_contype | model.geom_conaffinity).astype(bool))[0]:
        size, kind = model.geom_size[g], mujoco.mjtGeom(model.geom_type[g])
        if kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
            n = int(np.ceil(4 * size[1] / size[0])) + 1
            local = np.outer(np.linspace(-size[1], size[1], n), [0.0, 0.0, 1.0])
            radius = np.full(n, np.hypot(size[0], size[1] / max(n - 1, 1)))
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:  # cells at most SPHERE_CELL, and the box's thinnest half, across
            counts = np.ceil(size / min(SPHERE_CELL, size.min())).astype(int)
            cell = size / counts
            grids = [(np.arange(n) + 0.5) * 2 * c - h for n, c, h in zip(counts, cell, size, strict=True)]
            local = np.stack(np.meshgrid(*grids, indexing="ij"), axis=-1).reshape(-1, 3)
            radius = np.full(len(local), np.linalg.norm(cell))
        else:
            local = np.zeros((1, 3))
            radius = np.array([size[0] if kind == mujoco.mjtGeom.mjGEOM_SPHERE else model.geom_rbound[g]])
        found.append(np.column_stack([local @ data.geom_xmat[g].reshape(3, 3).T + data.geom_xpos[g], radius]))
    return np.concatenate(found)


def squeeze(model: mujoco.MjModel) -> float:
    """How far past contact a grip closes: inversely to the finger servos' mean stiffness (kp), within
    [0.04, 0.07] m: softer servos need a deeper squeeze to hold, a stiff one holds worse squeezed deep (the
    gripper's 40 N saturate either way; docs/planner.md, "Constants")."""
    return float(np.clip(0.12 / model.actuator_gainprm[:, 0].mean(), 0.04, 0.07))


@functools.cache
def grip(embodiment: str) -> Grip:
    """The embodiment's grip, solved once per machine and cached (``cached_solve``)."""
    return cached_solve("grip", embodiment, Grip, solve_grip)


def cached_solve(kind: str, embodiment: str, result: type, solve: Callable[[str], object]):
    """``solve(embodiment)`` (a frozen dataclass of arrays, an ``embodiment`` field first), kept in the cache
    directory (``ADVDEX_CACHE``, else ``$XDG_CACHE_HOME/advdex``, else ``~/.cache/advdex``) under a key of
    everything it depends on (the hand's MJCF, its mapping file, the code of the solve), so that a process does
    not spend the solve's 20-60 s again."""
    path = _cache_path(kind, embodiment)
    try:
        with np.load(path, allow_pickle=False) as saved:
            fields = {name: saved[name] for name in saved.files}
        return result(embodiment, **{k: v if v.ndim else v.item() for k, v in fields.items()})
    except (OSError, ValueError, KeyError, TypeError):
        pass
    found = solve(embodiment)
    try:
        write_npz(path, {k: np.asarray(v) for k, v in asdict(found).items() if k != "embodiment"})
    except OSError as error:
        note(f"the {kind} of {embodiment} could not be cached ({error}); it is solved again in every process")
    return found


def solver_sources() -> list[Path]:
    """The code a solve may run: the planner's solves (this module, ``wrap.py``), the simulator package, and
    advdex-common's top-level modules (JAAS, rotations, kinematics among them) and embodiments (a change in them
    can move the solved postures, and a trial with them)."""
    common = Path(jaas.__file__).parent
    sim = Path(hand_spec.__code__.co_filename).parent
    return [
        Path(__file__),
        Path(__file__).with_name("wrap.py"),
        *sorted(sim.glob("*.py")),
        *sorted(common.glob("*.py")),
        *sorted((common / "embodiments").glob("*.py")),
    ]


def _cache_path(kind: str, embodiment: str) -> Path:
    root = os.environ.get("ADVDEX_CACHE") or Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "advdex"
    digest = hashlib.sha256(hand_spec(embodiment).to_xml().encode())
    for source in solver_sources():
        digest.update(source.read_bytes())
    if embodiment != "mano":
        digest.update(shipped_mapping(embodiment).read_bytes())
    return Path(root) / f"{kind}s" / f"{embodiment}-{digest.hexdigest()[:16]}.npz"


def solve_grip(embodiment: str) -> Grip:
    """The embodiment's grip, solved (deterministic): the thumb's side opposes the fingers'
    side across the palm, the axis parallel to the palm, the centre straight under it and deep enough that an
    object as wide as the grip clears the palm."""
    hand = Posable(embodiment)
    matrix, lower, upper, seed = pinch_synergy()
    palm = palm_depth(hand)

    def solve(width: float, start: np.ndarray, keep: tuple | None, depth: float):
        def residuals(v):
            t, f = hand.tips(matrix @ v)
            d = f - t
            a = d / max(np.linalg.norm(d), 1e-9)
            c = (t + f) / 2
            below = c - (c @ a) * a  # the approach (wrist -> centre, across the axis) should be the palm normal
            r = [
                [10 * (np.linalg.norm(d) - width), 2 * PALM_NORMAL @ a, 10 * max(depth - c @ PALM_NORMAL, 0.0)],
                20 * (below - (below @ PALM_NORMAL) * PALM_NORMAL),
                0.02 * (v - seed),
            ]
            if keep is not None:
                centre, axis = keep
                r += [10 * (c - centre), 0.5 * np.cross(a, axis)]
            return np.concatenate(r)

        return least_squares(residuals, start, bounds=(lower, upper), diff_step=1e-3, method="dogbox")

    opposed = seed.copy()
    for k, slot in enumerate(THUMB_SLOTS):
        opposed[len(FINGER_LEVELS) + k] = THUMB_OPPOSED.get(slot, 0.0)
    starts = (seed, np.clip(opposed, lower, upper))
    depth = palm + CLEARANCE
    widest = min((solve(WIDEST, s, None, depth) for s in starts), key=lambda result: result.cost).x
    t, f = hand.tips(matrix @ widest)
    centre, axis = (t + f) / 2, (f - t) / np.linalg.norm(f - t)
    approach = centre - axis * (centre @ axis)
    approach /= np.linalg.norm(approach)
    postures, reached, midpoints, depths, spheres, v = [], [], [], [], [], widest
    for width in APERTURES[::-1]:
        v = solve(width, v, (centre, axis), depth).x
        t, f = hand.tips(matrix @ v)
        postures.append(matrix @ v)
        midpoints.append((t + f) / 2)
        depths.append(geom_reach(hand, approach) - midpoints[-1] @ approach)
        spheres.append(geom_spheres(hand, hand.model.geom_bodyid != hand.hand.root))
        reached.append(round(float(np.linalg.norm(f - t)), 6))  # float32 joints: 0.08 is 0.0799999982
    reach = float(centre @ approach) - palm_depth(hand, approach)
    solved = [np.array(values[::-1]) for values in (reached, postures, midpoints, depths, spheres)]
    return Grip(
        embodiment, solved[0], solved[1], centre, axis, approach, np.zeros(45), reach, squeeze(hand.model), *solved[2:]
    )
