"""The planner's skills, written once in JAAS for every embodiment: where to put the hand's grip (its pinch
centre and axis, from ``grip.py``) relative to an object, and the moves of approach, pre-shape, grasp, lift,
transport, release, retreat, push, press and tilt. A skill is a generator of row blocks (each (n, 54): the right
hand's JAAS slots, one row per control step); between blocks it may look at the simulator again (closed loop)."""

from __future__ import annotations

from collections.abc import Iterator
from typing import NamedTuple

import numpy as np
from scipy.spatial.transform import Rotation

from advdex_common import jaas
from advdex_common.embodiments.base import jaas_to_wrist
from advdex_eval.planner.grip import THUMB, Grip
from advdex_eval.planner.motion import HandPose, interpolate
from advdex_eval.planner.wrap import Wrap
from advdex_eval.tasks.objects import CATALOGUE
from advdex_eval.tasks.scene import read_meta
from advdex_eval.tasks.state import pose

Rows = Iterator[np.ndarray]
DOWN = np.array([0.0, 0.0, -1.0])
SPEED = 0.25  # m/s, the wrist's mean speed on long moves
YAWS = np.radians(np.arange(0, 360, 15))
CLEARANCE = 0.05  # m above whatever the hand passes over
LOW = 0.5  # the grip centre's height as a fraction of the object's (0.42, under the equator: no better)
TURN_HEIGHT = 0.12  # m over the pre-grasp pose where the hand turns sideways
PALM_GAP = 0.01  # m the palm keeps above an object's top when grasping
WRAP_MARGIN = 0.01  # m: an object within this of the grip's widest is wrapped (a power grasp), not pinched
CARRY_SPEED = 0.15  # m/s, the wrist's mean speed carrying an object
ROUND = 0.8  # an outline whose narrowest width is over this fraction of its widest is round
# a pinch of an object that is not round closes this many times the grip's squeeze past its width: flat sides
# take a harder squeeze as friction, a round object pops out of one; a power grasp keeps 1x (docs/planner.md,
# "Constants")
FLAT_SQUEEZE = 1.5
SECTION = 0.03  # m: the length of a section of an object tried for a grasp when the whole is too wide
WIDE_MARGIN = 0.02  # m: a band within this of the grip's widest is compared with its sections
ELONGATED = 0.10  # m: only an object at least this long is pinched by a section rather than whole
OFF_MIDDLE = 0.5  # m of width a section's distance from the middle counts as
SECTIONS = (None, *(s * d for d in np.arange(0.01, 0.065, 0.01) for s in (-1, 1)))  # offsets from its middle
WRAP_OPEN = 0.02  # m: a wrap comes in (and lets go) shaped for a cylinder this much wider than the object
# m a wrap closes past the object's radius: within the range that held every bottle (docs/planner.md, "Constants")
WRAP_SQUEEZE = 0.0125
OPEN_CLEARANCE = 0.035  # m a pinch opens wider than the object it comes down on
HAND_ROOM = 0.005  # m a pinch's opened hand keeps from anything beside the object as it comes down onto it
DRIFT = 0.003  # m: a pinch's wrist moves to where its tips' midpoint touches the object only when further off
# (the DexH13's: 3.1-20 mm for objects under 6.5 cm wide, 0.8-2.9 mm for 6.5-7.5 cm, 3.6 mm over 7.5; the
# human hand's 3.0-3.9 mm under 1.75 cm, 0-2.9 mm over; the gripper's 0)
FLOOR_CLEARANCE = 0.005  # m the hand's lowest point keeps above the bottom of an object it wraps
STOPPED_SHORT = 0.005  # m: a wrist this far from its last command at the end of a move was stopped on the way
# the share of its pinch closing that the thumb makes in a side pinch (no wrap: the DexH13's bottles). Closed all
# the way, the thumb, high on the bottle against the index only, and the fingers stacked below it make a couple
# that tilts the bottle in the grip; much less and the thumb does not hold it (docs/planner.md, "Constants")
SIDE_THUMB = 0.7


class Wrapped(NamedTuple):
    """A held wrap: the hand's world rotation and the canonical point it holds the object's axis at."""

    rotation: np.ndarray
    point: np.ndarray


def round_outline(points: np.ndarray) -> bool:
    """Whether an object's outline seen from above is about as wide every way (a ball, an upright can), not
    elongated (a doll): nothing on it faces a push from the side squarely, so it rolls or slides away from one."""
    xy = points[:, :2] - points[:, :2].mean(axis=0)
    widths = [np.ptp(xy @ [np.cos(yaw), np.sin(yaw)]) for yaw in YAWS[: len(YAWS) // 2]]
    return min(widths) > ROUND * max(widths)


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


class Planner:
    """One trial's planning state: the env (privileged simulator state), the embodiment's grip and wrap (None
    for a gripper), the trial's rng (timing and small noise) and the last commanded hand pose."""

    def __init__(self, env, grip: Grip, rng: np.random.Generator, wrap: Wrap | None = None):
        self.env, self.grip, self.rng, self.wrap = env, grip, rng, wrap
        self.hz = 1.0 / (env.substeps * env.timestep)
        hand = np.asarray(env.observation()["state"], float)[jaas.hand_slice("right")]
        rotation, position = jaas_to_wrist(hand)
        self.pose = HandPose(rotation, position, hand[jaas.FINGER_JOINTS])
        self.yaw, self.side, self.picked = 0.0, False, None  # the last grasp, and the last pick's arguments
        self.wrapped: Wrapped | None = None  # the last grasp, when it was a wrap
        self.came_in: np.ndarray | None = None  # the finger posture the last grasp came in with (it lets go to it)

    # ------------------------------------------------------------------ geometry

    def points(self, body: str, key: str | None = None) -> np.ndarray:
        """(N, 3) world surface points of object ``body`` (catalogue ``key``, default the body's name) now."""
        p = pose(self.env.model, self.env.data, body)
        return CATALOGUE[key or body].points @ Rotation.from_quat(p[3:], scalar_first=True).as_matrix().T + p[:3]

    def hand_at(
        self,
        centre,
        yaw: float,
        aperture: float | None = None,
        turn: np.ndarray | None = None,
        fingers: np.ndarray | None = None,
    ) -> HandPose:
        """The hand pose putting the grip's centre at ``centre`` with its axis horizontal at ``yaw`` and its
        approach pointing down, then turned by ``turn`` (a world rotation about the centre). The centre is where
        the tips' midpoint is at the pose's aperture (``aperture``, else the current one unless ``fingers``)."""
        axis = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        world = np.stack([axis, np.cross(DOWN, axis), DOWN], axis=1)
        if turn is not None:
            world = turn @ world
        rotation = world @ self.grip.frame().T
        if fingers is None and aperture is None:
            fingers, aperture = self.pose.fingers, self.pose.aperture
        elif fingers is None:
            fingers = self.grip.posture(aperture)
        position = np.asarray(centre, float) - rotation @ self.grip.centre_at(aperture)
        return HandPose(rotation, position, fingers, aperture)

    def side_turn(self, yaw: float) -> np.ndarray:
        """The turn (about the grip's horizontal axis at ``yaw``) that makes the grip approach sideways, with
        the hand's thumb side (canonical +Z: the index finger over the ring finger) up (a gripper's jaw axis is
        canonical Z: either turn)."""
        axis = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        turns = [rotation_about(axis, s * np.pi / 2) for s in (1, -1)]
        return max(turns, key=lambda turn: self.hand_at(np.zeros(3), yaw, turn=turn).rotation[2, 2])

    def turn_of(self, yaw: float, side: bool) -> np.ndarray | None:
        return self.side_turn(yaw) if side else None

    def approach_of(self, yaw: float, side: bool) -> np.ndarray:
        """The world direction the grip approaches along at ``yaw`` (down, or sideways for a side grasp)."""
        turn = self.turn_of(yaw, side)
        return DOWN if turn is None else turn @ DOWN

    def comfort(self, yaw: float, side: bool = False) -> float:
        """How far the forearm (canonical +X) points forward (+x) at ``yaw``: lower is more natural."""
        return float(self.hand_at(np.zeros(3), yaw, turn=self.turn_of(yaw, side)).rotation[0, 0])

    def grasp_of(
        self,
        points: np.ndarray,
        height: float | None = None,
        side: bool = False,
        palm_gap: float = PALM_GAP,
        around: np.ndarray | None = None,
    ) -> tuple[np.ndarray, float, float]:
        """Where and how to pinch an object given its world points: (centre, yaw, width across the pinch). The
        centre is at the middle of the object's height (at least 1.2 cm up, at most 3 cm under its top, the palm
        at least ``palm_gap`` over the top) or at ``height``; the yaw makes the object narrowest across the
        pinch, then the forearm most natural (for a grasp from above, or from the side with ``side``), among the
        yaws at which the opened fingers come down clear of the points ``around`` it (``intrusion``, ``_pinch``)."""
        bottom, top = points[:, 2].min(), points[:, 2].max()
        if height is None:
            z = np.clip(bottom + LOW * (top - bottom), bottom + 0.012, max(top - 0.03, bottom + 0.012))
            z = min(max(z, top - self.grip.reach + palm_gap), top - 0.01)
        else:
            z = height
        band = points[np.abs(points[:, 2] - z) < 0.015]
        band = band if len(band) >= 10 else points
        # the whole band first; if it is too wide, sections of it along its length (a doll's legs or torso, not
        # its arms): the narrowest, a section's distance from the middle counted as width (OFF_MIDDLE)
        middle = band[:, :2].mean(axis=0)
        length = np.linalg.svd(band[:, :2] - middle, full_matrices=False)[2][0]
        along = (band[:, :2] - middle) @ length
        across = np.arctan2(length[1], length[0]) + np.pi / 2
        found = []  # (cost, pinch) of the candidates
        for offset in SECTIONS:  # a section is pinched across the object's length only
            part = band if offset is None else band[np.abs(along - offset) < SECTION / 2]
            yaws = YAWS if offset is None else (across, across + np.pi)
            if len(part) >= 10 and (pinch := self._pinch(part, z, yaws, side, around)) is not None:
                roomy = pinch[2] + WIDE_MARGIN <= self.grip.max_aperture or np.ptp(along) < ELONGATED
                if offset is None and roomy:
                    return pinch
                found.append((pinch[2] + OFF_MIDDLE * abs(offset or 0.0), pinch))
        if not found:
            raise RuntimeError(f"the object is wider than the {self.grip.embodiment} grip opens")
        return min(found, key=lambda f: f[0])[1]

    def _pinch(
        self, band: np.ndarray, z: float, yaws, side: bool, around: np.ndarray | None = None
    ) -> tuple[np.ndarray, float, float] | None:
        """The best pinch of one horizontal band of points at height z over ``yaws``, or None if none fits: the
        narrowest across, then the most natural, of those that come down clear of ``around``; if none does, the
        one that comes least far into the room kept round the hand, unless every one strikes something (then
        the depth of a strike does not say which is harmless: the best as if nothing were around)."""
        centre = np.array([*band[:, :2].mean(axis=0), z])
        found = []
        for yaw in yaws:
            u = np.array([np.cos(yaw), np.sin(yaw)])
            across = band[:, :2] @ u
            width = float(np.ptp(across))
            if width + 0.005 > self.grip.max_aperture:
                continue
            middle = centre.copy()  # the middle of the extent across the pinch, the mean along the other way
            middle[:2] += ((across.max() + across.min()) / 2 - centre[:2] @ u) * u
            found.append((width + 0.03 * self.comfort(yaw, side), middle, float(yaw), width))
        found.sort(key=lambda pinch: pinch[0])
        if not found or around is None or side:
            return found[0][1:] if found else None
        least = (HAND_ROOM, found[0])
        for pinch in found:
            depth = self.intrusion(*pinch[1:], around)
            if depth == 0.0:
                return pinch[1:]
            least = min(least, (depth, pinch), key=lambda kept: kept[0])
        return least[1][1:]

    def opening(self, width: float) -> float:
        """The aperture a pinch of an object ``width`` wide comes down opened to (OPEN_CLEARANCE wider, at most
        the grip's widest)."""
        return min(width + OPEN_CLEARANCE, self.grip.max_aperture)

    def intrusion(self, centre: np.ndarray, yaw: float, width: float, around: np.ndarray) -> float:
        """How far (m) the points ``around`` (other objects, walls) come inside the HAND_ROOM kept round a pinch
        from above at ``centre`` and ``yaw`` of an object ``width`` wide, 0 where they are clear: the hand's
        collision geoms (``Grip.spheres_at``, the pre-shape's opening) swept down onto the grip's centre, then
        along to where the tips' midpoint touches the object (``pick``)."""
        opened = self.opening(width)
        lowered, touch = self.hand_at(centre, yaw, fingers=self.grip.posture(opened)), self.hand_at(centre, yaw, width)
        spheres = self.grip.spheres_at(opened)
        steps = int(np.ceil(np.linalg.norm(touch.position - lowered.position) / HAND_ROOM)) + 1
        wrists = lowered.position + np.linspace(0.0, 1.0, steps)[:, None] * (touch.position - lowered.position)
        balls = (wrists[:, None, :] + spheres[:, :3] @ lowered.rotation.T).reshape(-1, 3)
        reach = np.tile(spheres[:, 3], steps) + HAND_ROOM
        extent = (np.linalg.norm(balls[:, :2] - centre[:2], axis=1) + reach).max()
        near = around[np.linalg.norm(around[:, :2] - centre[:2], axis=1) < extent]
        # a ball's sweep down from high above: the points within its reach of the vertical ray up from its centre
        offset = near[None, :, :] - balls[:, None, :]
        distance = np.where(offset[..., 2] > 0, np.linalg.norm(offset[..., :2], axis=2), np.linalg.norm(offset, axis=2))
        return float(np.maximum(reach[:, None] - distance, 0.0).max(initial=0.0))

    def around(self, body: str) -> np.ndarray:
        """World surface points of everything in the scene but ``body`` (objects, fixtures, distractors), now."""
        things = read_meta(self.env.model)["things"]
        return np.concatenate([self.points(name, key)[::4] for name, key in things.items() if name != body])

    # ------------------------------------------------------------------ moves

    def jitter(self, scale: float = 0.002) -> np.ndarray:
        return self.rng.normal(0.0, scale, 3)

    def go(self, target: HandPose, seconds: float | None = None) -> np.ndarray:
        """Rows moving the hand to ``target`` in about ``seconds`` (default: from the distance), timing varied."""
        if seconds is None:
            seconds = max(0.6, np.linalg.norm(target.position - self.pose.position) / SPEED)
        seconds *= 1.0 + self.rng.uniform(-0.1, 0.2)
        rows = interpolate(self.pose, target, round(seconds * self.hz))
        self.pose = target
        return rows

    def hold(self, seconds: float) -> np.ndarray:
        return self.go(self.pose, seconds)

    def stopped_short(self) -> bool:
        """Whether the wrist stopped more than STOPPED_SHORT from the last commanded pose: the hand came down on
        something, and the arm's force limit holds it there (sim.wrist_force)."""
        hand = np.asarray(self.env.observation()["state"], float)[jaas.hand_slice("right")]
        return float(np.linalg.norm(jaas_to_wrist(hand)[1] - self.pose.position)) > STOPPED_SHORT

    # ------------------------------------------------------------------ skills

    def pick(
        self,
        body: str,
        key: str | None = None,
        lift: float = 0.12,
        height: float | None = None,
        side: bool = False,
        power: bool | None = None,
        tries: int = 3,
    ) -> Rows:
        """Approach with the grip pre-shaped (from above, or with ``side`` from beside the object, coming in
        along the grip's approach), close, lift ``lift`` metres. A side grasp is a power grasp: the hand's wrap
        when it holds an object so wide (the fingers curl round it against the palm, the thumb closes on it from
        the other side, its axis upright), else the hand comes in flat along its pinch's approach and closes the
        pinch round it. From above it is one when ``power`` or (None) when the object is too wide for a pinch,
        else a pinch. When the object did not come up with the hand (closed loop: it slipped or was pushed),
        open, back off and grasp again from where it lies, up to ``tries`` times."""
        self.picked = (body, key, lift, height, side, power)
        for attempt in range(tries):
            points, around = self.points(body, key), self.around(body)
            bottom = float(points[:, 2].min())
            centre, yaw, width = self.grasp_of(points, height, side, around=around)
            if attempt:
                yield from self.release(0.06)
            self.yaw, self.side, self.wrapped = yaw, side, None
            opened = self.grip.posture(self.opening(width))
            # a pinch closes past the object; harder on flat sides, whose contact normals lie along the pinch
            # wherever the tips land, than on a curved one, which a hard squeeze pops out (module constants)
            round_ = round_outline(points)
            squeeze = self.grip.squeeze * (1.0 if round_ else FLAT_SQUEEZE)
            aperture, closed = width - squeeze, None
            if side and self.wrap is not None and self.wrap.holds(width / 2):
                centre, opened, closed = self.wrap_at(centre, width / 2, bottom)
                aperture = None
            elif side:
                opened = self.grip.open_fingers  # flat: nothing stands off the palm on the way in
                closed = self.grip.posture(aperture)  # the thumb only part of the way (SIDE_THUMB)
                closed[THUMB] = opened[THUMB] + SIDE_THUMB * (closed[THUMB] - opened[THUMB])
            elif width + WRAP_MARGIN > self.grip.max_aperture if power is None else power:
                # a power grasp from above: the palm comes down onto the object's top, the fingers open flat;
                # a round object's is met with the thumb already opposed (closing moves it along the grip's
                # axis: swept in from the side, it rolls a ball out of the grip)
                opened = self.grip.thumb_opposed() if round_ else self.grip.open_fingers
                centre, yaw, width = self.grasp_of(points, height, side, palm_gap=0.0, around=around)
                self.yaw = yaw
                aperture = width - self.grip.squeeze
            ready = centre
            if self.wrapped is not None:
                ready = centre - self.approach_of(yaw, side) * 0.04
            elif side:  # the pinch round it: the object against the palm, the fingers wrap past its middle
                approach = self.approach_of(yaw, side)
                half = np.ptp(points @ approach) / 2
                centre = centre + approach * (self.grip.reach - half - PALM_GAP)
                ready = centre - approach * (half + 0.03)
            above = ready + [0, 0, points[:, 2].max() - ready[2] + CLEARANCE]
            if side:  # turn sideways high over the object: the hand turns about its wrist, its fingers sweep
                high = [*self.pose.position[:2], max(self.pose.position[2], above[2] + TURN_HEIGHT)]
                yield self.go(self.pose.but(position=np.array(high)))
                yield self.go(self.held_at(above + [0, 0, TURN_HEIGHT], fingers=opened))
            yield self.go(self.held_at(above + self.jitter(), fingers=opened))
            if side:
                yield self.go(self.held_at(ready + self.jitter(0.001), fingers=opened), 0.8)
            yield self.go(self.held_at(centre + self.jitter(0.001), fingers=opened), 0.8)
            self.came_in = opened
            if closed is None and not side and self.wrapped is None:
                # from above: the wrist to where the tips' midpoint is on the centre as they touch the object (an
                # aperture of its width), then the grip closes with the wrist still. The DexH13's fingers close and
                # its thumb stays (its midpoint drifts 2 cm over its apertures): the wrist moving to the squeeze's
                # place as the grip closed (about 1 cm on the 7 cm cup) left the cup tilted in the grip. Where
                # that place is under DRIFT off, the hand is there already.
                touch, lowered = self.held_at(centre, width), self.held_at(centre, fingers=opened)
                if np.linalg.norm(touch.position - lowered.position) > DRIFT:
                    yield self.go(touch.but(fingers=opened), 0.3)
                yield self.go(touch.but(fingers=self.grip.posture(aperture)), 0.5)
            else:
                yield self.go(self.held_at(centre, aperture, closed), 0.5)
            yield self.hold(0.3)
            yield self.go(self.pose.but(position=self.pose.position + [0, 0, lift]), 1.2)
            if self.points(body, key)[:, 2].min() > bottom + 0.5 * lift or not self.on_table(body, key):
                return

    def wrap_at(self, centre, radius: float, bottom: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Set up a wrap of an upright object of ``radius`` whose axis passes through ``centre`` (at the grasp's
        height, raised until the hand's lowest point clears the object's ``bottom``), approached along the last
        grasp's side approach: (the axis point to hold, the posture to come in with, the posture to close to)."""
        wrap, k = self.wrap, self.wrap.nearest(radius)
        approach = self.approach_of(self.yaw, True)
        world = np.stack([np.cross(-approach, -DOWN), -approach, -DOWN], axis=1)  # the cylinder's frame, upright
        rotation = world @ wrap.frame(radius).T
        loose = wrap.posture(radius + WRAP_OPEN)
        self.wrapped = Wrapped(rotation, wrap.centres[k])
        height = max(float(centre[2]), bottom + FLOOR_CLEARANCE - float(wrap.lowest[k]))
        return np.array([*centre[:2], height]), loose, wrap.posture(radius - WRAP_SQUEEZE)

    def held_at(self, centre, aperture: float | None = None, fingers: np.ndarray | None = None) -> HandPose:
        """The hand pose holding ``centre`` as the last grasp did: hand_at with its yaw and approach (from above
        or from the side), or a wrap's rotation with its axis point at ``centre``."""
        if self.wrapped is not None:
            rotation, point = self.wrapped
            fingers = self.pose.fingers if fingers is None else fingers
            return HandPose(rotation, np.asarray(centre, float) - rotation @ point, fingers)
        return self.hand_at(centre, self.yaw, aperture, self.turn_of(self.yaw, self.side), fingers)

    def release(self, back: float = 0.12) -> Rows:
        """Open the hand and back off ``back`` metres: up, or first out along the approach after a side grasp.
        The hand opens only to the posture the grasp came in with until it is out, then flat: opened flat at once,
        a wrap's fingers and thumb swept the bottle over, and a pinch's fingers swept a marker lying against the
        basket's wall up and over it."""
        loose = self.grip.open_fingers if self.came_in is None else self.came_in
        yield self.go(self.pose.but(fingers=loose, aperture=None), 0.5)
        if self.side:
            out = -self.approach_of(self.yaw, True) * 0.06
            yield self.go(self.pose.but(position=self.pose.position + out), 0.6)
        yield self.go(self.pose.but(position=self.pose.position + [0, 0, back], fingers=self.grip.open_fingers), 0.8)

    def on_table(self, body: str, key: str | None = None) -> bool:
        """Whether the object is still on the table (within it and not fallen off), i.e. worth grasping."""
        points = self.points(body, key)
        return bool(points[:, 2].min() > -0.05 and np.all(np.abs(points[:, :2].mean(0) - [0.12, 0.0]) < [0.40, 0.34]))

    def holding(self, body: str, key: str | None = None) -> bool:
        """Whether the object hangs in the grip: near the grip centre and off what it rested on."""
        return self.at_grip(body, key) and bool(self.points(body, key)[:, 2].min() > 0.01)

    def at_grip(self, body: str, key: str | None = None) -> bool:
        """Whether some of the object is within 4 cm of the grip centre (held, or pushed along the table)."""
        return bool(np.linalg.norm(self.points(body, key) - self.grip_centre(), axis=1).min() < 0.04)

    def place(
        self, body: str, xy, floor: float, over: float, key: str | None = None, drop: float = 0.015, tries: int = 3
    ) -> Rows:
        """Carry the held object over ``xy`` with its bottom ``over`` metres up (slowly: the grip is only as
        strong as the hand), put it over ``xy`` again from where it hangs in the grip now, lower it until its
        bottom is ``drop`` above ``floor``, open, retreat up. An object dropped on the way, or not lifted by the
        pick, is picked again (as the last ``pick`` did) and carried again, up to ``tries``; one that is not in
        the hand then (it fell off the table) is left, the hand opened where it is."""
        for _ in range(tries):
            if self.holding(body, key):  # else the pick did not lift it: nothing to carry
                target, below, bottom = self.hanging_over(body, key, xy)
                carry = self.held_at(target + [0, 0, max(over, bottom) + below] + self.jitter())
                yield self.go(carry, max(1.0, np.linalg.norm(carry.position - self.pose.position) / CARRY_SPEED))
            if self.holding(body, key) or not self.on_table(body, key) or self.picked is None:
                break
            picked_body, picked_key, lift, height, side, power = self.picked
            yield from self.pick(body, key, lift, height if picked_body == body else None, side, power)
        if not self.holding(body, key):  # dropped off the table (or not picked up again): nothing to put down
            yield from self.release()
            return
        target, below, _ = self.hanging_over(body, key, xy)  # it may have shifted in the grip on the way
        yield self.go(self.held_at([*target[:2], self.grip_centre()[2]]), 0.4)
        yield self.go(self.held_at(target + [0, 0, floor + drop + below]), 0.9)
        yield from self.release()

    def hanging_over(self, body: str, key: str | None, xy) -> tuple[np.ndarray, float, float]:
        """From where the held object hangs now: the grip centre's xy (z 0) that puts the object's middle over
        ``xy``, the height from the object's bottom up to the grip centre, and the bottom's height."""
        points, centre = self.points(body, key), self.grip_centre()
        bottom = points[:, 2].min()
        return np.array([*(np.asarray(xy[:2]) + centre[:2] - points[:, :2].mean(0)), 0.0]), centre[2] - bottom, bottom

    def grip_centre(self) -> np.ndarray:
        """The point the last commanded pose holds an object at, in the world: the grip centre (at its
        aperture), or a wrap's axis point."""
        point = self.grip.centre_at(self.pose.aperture) if self.wrapped is None else self.wrapped.point
        return self.pose.rotation @ point + self.pose.position
