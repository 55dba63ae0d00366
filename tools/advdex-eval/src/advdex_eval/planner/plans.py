"""One plan per task, composed of the skills: what to grasp, where to put it, how to push, press or pour.
A plan is a generator of row blocks (skills.Planner); it reads the task's privileged ``info`` and, between
blocks, the simulator's state (closed loop: a push is corrected from where the cube went, a press goes down
until the button is in)."""

from __future__ import annotations

import itertools

import numpy as np
from scipy.spatial.transform import Rotation

from advdex_eval.planner.skills import CARRY_SPEED, Planner, Rows, rotation_about
from advdex_eval.tasks.grasp_single import in_receptacle
from advdex_eval.tasks.objects import LEAD_IN_LENGTH, STICK_HANDLE, STICK_SHAFT
from advdex_eval.tasks.state import body_id, pose, support

UP = np.array([0.0, 0.0, 1.0])
TALL = 0.08  # m: objects taller than this are grasped near their top, from above
BOTTLE_GRASP = 0.07  # m over a bottle's bottom: the middle of its body, near its centre of mass
# packing objects into a box: an object is elongated (it is worth turning to fit) when ELONGATED_RATIO times
# longer than wide (a cube's or a ball's longest extent has no direction); the end spots keep PACK_MARGIN (m) from
# the walls; a layout's room is LEAST_GAP times its least gap plus each gap up to ROOM (m), less TURN_COST (m) a turn
ELONGATED_RATIO, PACK_MARGIN, ROOM, TURN_COST, LEAST_GAP = 1.3, 0.01, 0.02, 0.005, 3.0
# putting down: the planned spot is kept while it clears what lies in the box now by ROOM_NOW (m); else the
# clearest place on a SPOT_GRID (m) grid
ROOM_NOW, SPOT_GRID = 0.005, 0.005
# tool_use: moves at most to line the tip up at the entrance, to within (m); how high the stick is carried (m)
# when the grip presses it onto the table with over PRESSED times its weight
LINE_UP_TRIES, LINED_UP, STICK_LIFT, PRESSED = 4, 0.002, 0.015, 15.0
# push_cube: how far behind the cube's corner the closed grip comes down (m), the first that does not land on it
PUSH_STANDOFFS = (0.035, 0.055, 0.075)
LIE_DIRECTIONS = [np.array([np.cos(a), np.sin(a)]) for a in np.radians([0, 45, 90, 135])]  # besides as it lies


def grasp_height(p: Planner, body: str, key: str | None = None, below_top: float = 0.03) -> float | None:
    """Tall objects (bottles, cups) are pinched ``below_top`` under their top, clear of the hand's palm."""
    z = p.points(body, key)[:, 2]
    return float(z.max() - below_top) if np.ptp(z) > TALL else None


def in_box(p: Planner, body: str, box: dict) -> bool:
    """Whether ``body`` is inside the open box ``box`` (an info "receptacle") now."""
    return in_receptacle(p.env.model, p.env.data, body, body, box)[0]


def footprint(p: Planner, body: str, key: str | None) -> tuple[np.ndarray, float, float]:
    """An object's outline seen from above now: its longest horizontal axis (unit, xy), its length along that axis
    and its width across it."""
    points = p.points(body, key)[:, :2]
    axes = np.linalg.svd(points - points.mean(0), full_matrices=False)[2]
    length, width = (float(np.ptp(points @ axis)) for axis in axes)
    return axes[0], length, width


def packing(p: Planner, targets: list[str], keys: list[str], box: dict) -> tuple[list, np.ndarray]:
    """Where the targets go in the open box: (for each, the direction its longest extent lies along when it is
    put down, None for a target that is not elongated (ELONGATED_RATIO); its spot, xy from the box's centre).
    The layouts tried (``spread``: along the box's middle line, or zigzag) have each elongated target lying as it
    lies now or turned along the box's length, its width or either diagonal (TURN_COST); the layout kept leaves
    the most room: LEAST_GAP times the least gap between the outlines and to the walls, plus each gap up to ROOM
    (one target: at the centre, turned only if that gives it more room)."""
    inner = np.asarray(box["inner"], float)
    outlines, axes, options = [], [], []
    for target, key in zip(targets, keys, strict=True):
        points = p.points(target, key)[:, :2]
        outlines.append((points - points.mean(0))[::8])
        axis, length, width = footprint(p, target, key)
        axes.append(axis)
        options.append([axis, *LIE_DIRECTIONS] if length >= ELONGATED_RATIO * width else [None])
    best = (-np.inf, None, None)
    for zigzag in (False, True) if len(targets) > 1 else (False,):
        for lies in itertools.product(*options):
            shapes = [turned(*shape) for shape in zip(outlines, axes, lies, strict=True)]
            spots = spread(shapes, inner, zigzag)
            gaps = clearances([shape + spot for shape, spot in zip(shapes, spots, strict=True)], inner)
            turns = sum(lie is not None and lie is not choice[0] for lie, choice in zip(lies, options, strict=True))
            room = LEAST_GAP * float(gaps.min()) + float(np.minimum(gaps, ROOM).sum()) - TURN_COST * turns
            if room > best[0]:
                best = (room, list(lies), spots)
    return best[1], best[2]


def turned(outline: np.ndarray, axis: np.ndarray, lie: np.ndarray | None) -> np.ndarray:
    """An outline (xy about its middle) turned so that its longest extent, along ``axis`` now, lies along ``lie``
    (None: as it is)."""
    if lie is None:
        return outline
    turn = np.arctan2(lie[1], lie[0]) - np.arctan2(axis[1], axis[0])
    c, s = np.cos(turn), np.sin(turn)
    return outline @ np.array([[c, s], [-s, c]])


def spread(shapes: list[np.ndarray], inner: np.ndarray, zigzag: bool) -> np.ndarray:
    """Spots (xy from the box's centre) for outlines in order along the box's length: on its middle line with
    equal gaps between them and to the end walls; or, ``zigzag``, the first and last as far out as they fit
    PACK_MARGIN inside the walls and the others evenly between, each as far to one side as it fits, sides
    alternating (three 7 cm objects in a basket 15 x 19 cm)."""
    k = int(np.argmax(inner))
    line, side = np.eye(2)[k], np.eye(2)[1 - k]
    low, high = np.array([s[:, k].min() for s in shapes]), np.array([s[:, k].max() for s in shapes])
    if not zigzag:
        gap = (2 * inner[k] - (high - low).sum()) / (len(shapes) + 1)
        along = -inner[k] + gap * np.arange(1, len(shapes) + 1) + np.cumsum([0.0, *(high - low)[:-1]]) - low
        return along[:, None] * line
    room = [inner - PACK_MARGIN - np.abs(s).max(axis=0) for s in shapes]
    along = np.linspace(-room[0][k], room[-1][k], len(shapes))
    across = [(-1) ** n * max(0.0, r[1 - k]) for n, r in enumerate(room)]
    return along[:, None] * line + np.array(across)[:, None] * side


def clearances(shapes: list[np.ndarray], inner: np.ndarray) -> np.ndarray:
    """The gaps (m) between placed outlines (xy from the box's centre; negative where they overlap: the widest
    separation along the line between their middles and the box's axes) and between each and the walls."""
    gaps = [float((inner - np.abs(shape)).min()) for shape in shapes]
    for a, b in itertools.combinations(shapes, 2):
        between = b.mean(0) - a.mean(0)
        directions = [between / max(np.linalg.norm(between), 1e-9), *np.eye(2)]
        gaps.append(max(separation(a, b, d) for d in directions))
    return np.array(gaps)


def separation(a: np.ndarray, b: np.ndarray, direction: np.ndarray) -> float:
    """How far apart two outlines are along ``direction`` (negative: they overlap along it), either order."""
    pa, pb = a @ direction, b @ direction
    return float(max(pb.min() - pa.max(), pa.min() - pb.max()))


def pick_into(p: Planner, targets: list[str], box: dict, keys: list[str] | None = None, rounds: int = 3) -> Rows:
    """Every target into the open box, one after another, each to its own spot, turned as ``packing`` says, or,
    when what is in the box already has moved into that spot (a ball or a marker rolls), to where there is room
    now (``room_now``); the ones not in the box afterwards (dropped, knocked out) are picked again from where they
    are, ``rounds`` times at most."""
    keys = keys or targets
    lies, spots = packing(p, targets, keys, box)
    for _ in range(rounds):
        todo = [plan for plan in zip(targets, keys, lies, spots, strict=True) if not in_box(p, plan[0], box)]
        for target, key, lie, spot in todo:
            if not p.on_table(target, key):
                continue
            yield from p.pick(target, key, height=grasp_height(p, target, key))
            if lie is not None:  # also undoes a turn in the grip
                yield from align(p, target, key, lie)
            inside = [(t, k) for t, k in zip(targets, keys, strict=True) if t != target and in_box(p, t, box)]
            xy = np.asarray(box["pos"][:2]) + room_now(p, target, key, spot, box, inside)
            yield from p.place(target, xy, floor=0.0, over=box["height"] + 0.04, key=key)


def room_now(p: Planner, target: str, key: str | None, spot: np.ndarray, box: dict, inside: list) -> np.ndarray:
    """Where in the box (xy from its centre) the held ``target``, as it lies in the grip now, goes: its spot when
    the box is empty or when it clears the walls and the objects in the box (``inside``: (body, key) pairs) by
    ROOM_NOW as they lie now, else the place on a SPOT_GRID grid over the box's floor that clears them most. Put
    down on another object, an object rests on it over the rim (pressed into it, it was pushed aside only by an
    arm without force limits, sim.wrist_force)."""
    inner, centre = np.asarray(box["inner"], float), np.asarray(box["pos"][:2], float)
    points = p.points(target, key)[:, :2]
    shape = (points - points.mean(0))[::8]
    others = [p.points(body, k)[::8, :2] - centre for body, k in inside]

    def clearance(at: np.ndarray) -> float:
        placed = shape + at
        gaps = [float((inner - np.abs(placed)).min())]
        for other in others:
            between = other.mean(0) - at
            directions = [between / max(np.linalg.norm(between), 1e-9), *np.eye(2)]
            gaps.append(max(separation(placed, other, d) for d in directions))
        return min(gaps)

    if not others or clearance(spot) >= ROOM_NOW:
        return spot
    axes = [np.arange(-half, half + 1e-9, SPOT_GRID) for half in inner]
    grid = np.array([(x, y) for x in axes[0] for y in axes[1]])
    return grid[int(np.argmax([clearance(at) for at in grid]))]


def align(p: Planner, body: str, key: str | None, direction: np.ndarray) -> Rows:
    """Turn a held object about the vertical through the grip until its longest horizontal extent lies along
    ``direction`` (the smaller of the two turns)."""
    axis, _, _ = footprint(p, body, key)
    turn = np.arctan2(direction[1], direction[0]) - np.arctan2(axis[1], axis[0])
    turn = (turn + np.pi / 2) % np.pi - np.pi / 2
    p.yaw += turn
    yield p.go(p.held_at(p.grip_centre()), max(0.4, abs(turn)))


def pick_and_place(p: Planner, info: dict) -> Rows:
    """grasp_single, box_doll: the target into the receptacle."""
    yield from pick_into(p, [info["target"]], info["receptacle"], [info["target_object"]])


def pick_all(p: Planner, info: dict) -> Rows:
    """grasp_multi: every target into the basket."""
    yield from pick_into(p, info["targets"], info["receptacle"])


def stand_bottle(p: Planner, body: str, xy, floor: float, over: float) -> Rows:
    """Pick the bottle from the side (its fingers stacked along it: it does not swing in the grip), carry it
    upright, set it down standing on ``floor`` at ``xy``, let go."""
    bottom = float(p.points(body)[:, 2].min())
    yield from p.pick(body, height=bottom + BOTTLE_GRASP, lift=max(0.12, over + 0.02), side=True)
    yield from p.place(body, xy, floor=floor, over=over, drop=0.004)
    yield p.hold(1.5)


def move_bottle(p: Planner, info: dict) -> Rows:
    yield from stand_bottle(p, info["target"], info["area"]["pos"], floor=0.0, over=0.03)


def stack_bottle(p: Planner, info: dict) -> Rows:
    rack = info["rack"]
    yield from stand_bottle(p, info["target"], rack["pos"], floor=rack["top"], over=rack["top"] + 0.05)


def push_cube(p: Planner, info: dict, tries: int = 4) -> Rows:
    """Closed grip behind the cube, lowered to its middle (lowered again farther back when the hand came down on
    the cube), pushed along the line to the target; corrected from where the cube ended, up to ``tries`` pushes."""
    body, goal = info["target"], np.asarray(info["goal"]["pos"][:2])
    closed = p.grip.posture(0.0)
    for _ in range(tries):
        points = p.points(body)
        cube, half = points[:, :2].mean(0), float(np.ptp(points[:, 0])) / 2
        offset = goal - cube
        if np.linalg.norm(offset) < 0.012:
            break
        direction = offset / np.linalg.norm(offset)
        yaw = np.arctan2(direction[1], direction[0]) + np.pi / 2  # the pinch axis across the push
        yaw = min((yaw, yaw + np.pi), key=p.comfort)
        z = float(points[:, 2].min()) + 0.02
        end = np.array([*(goal - direction * (half + 0.012)), z])
        for standoff in PUSH_STANDOFFS:  # farther back when the hand came down on the cube
            start = np.array([*(cube - direction * (half * np.sqrt(2) + standoff)), z])
            yield p.go(p.hand_at(start + [0, 0, 0.08], yaw, fingers=closed))
            yield p.go(p.hand_at(start, yaw, fingers=closed), 0.7)
            if not p.stopped_short():
                break
        yield p.go(p.hand_at(end, yaw, fingers=closed), max(1.0, np.linalg.norm(end - start) / 0.12))
        yield p.hold(0.3)
        yield p.go(
            p.hand_at(start + [0, 0, 0.08], yaw, fingers=closed).but(
                position=p.pose.position - np.r_[direction * 0.03, -0.08]
            ),
            0.7,
        )


def press_button(p: Planner, info: dict, step: float = 0.004) -> Rows:
    """The closed grip over the cap, lowered step by step until the button is pressed in (90% of its travel)."""
    button = info["button"]
    model, data = p.env.model, p.env.data
    joint = model.jnt_qposadr[model.joint(button["joint"]).id]
    top = float(p.points(button["body"], info["target_object"])[:, 2].max())
    cap = data.xpos[body_id(model, button["body"])]
    yaw = min(np.radians(np.arange(0, 360, 30)), key=p.comfort)
    closed = p.grip.posture(0.0)
    centre = np.array([cap[0], cap[1], top + 0.06])
    yield p.go(p.hand_at(centre, yaw, fingers=closed))
    yield p.go(p.hand_at(centre - [0, 0, 0.05], yaw, fingers=closed), 0.8)
    for _ in range(round(0.08 / step)):
        if -data.qpos[joint] >= 0.9 * button["travel"]:
            break
        yield p.go(p.pose.but(position=p.pose.position - [0, 0, step]), 0.1)
    yield p.hold(0.3)
    yield p.go(p.pose.but(position=p.pose.position + [0, 0, 0.08]), 0.8)


def pour_water(p: Planner, info: dict) -> Rows:
    """Pinch the cup near its rim, lift it, turn the pinch to point at the bowl, carry the cup beside the bowl's
    centre and tilt it about the horizontal axis across the pinch, so its mouth turns toward the bowl."""
    bowl = np.asarray(info["bowl"]["pos"], float)
    body = info["target"]
    yield from p.pick(
        body, info["target_object"], height=grasp_height(p, body, info["target_object"], 0.025), lift=0.16, power=False
    )
    cup = p.points(body, info["target_object"])[:, :2].mean(0)
    toward = (bowl[:2] - cup) / np.linalg.norm(bowl[:2] - cup)
    yaw = np.arctan2(toward[1], toward[0])
    yaw = min((yaw, yaw + np.pi), key=p.comfort)
    centre = p.grip_centre()
    yield p.go(p.hand_at(centre, yaw), 0.8)  # a turn about the vertical through the grip, the cup with it
    over = np.array([*(bowl[:2] - toward * 0.05), bowl[2] + info["bowl"]["height"] + 0.11])
    yield p.go(p.hand_at(over, yaw))
    axis = np.cross(UP, [*toward, 0.0])
    for angle, seconds in ((1.2, 2.0), (2.3, 1.5)):  # slowly at first: the balls flow out, not splash
        yield p.go(p.hand_at(over, yaw, turn=rotation_about(axis, angle)), seconds)
    yield p.hold(1.5)


def stick_frame(p: Planner, body: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stick's shaft tip, the shaft's direction (unit, horizontal) and its handle's centre, world, now."""
    position, quat = np.split(pose(p.env.model, p.env.data, body), [3])
    rotation = Rotation.from_quat(quat, scalar_first=True).as_matrix()
    tip = position + rotation @ (np.asarray(STICK_SHAFT.pos) + [0.0, STICK_SHAFT.size[1], 0.0])
    direction = np.array([*rotation[:2, 1], 0.0])
    return tip, direction / np.linalg.norm(direction), position + rotation @ np.asarray(STICK_HANDLE.pos)


def tool_use(p: Planner, info: dict) -> Rows:
    """Pinch the stick's handle across its front and back faces (the grip's axis along the shaft, the thumb in
    front), slide the stick on the table until its tip is behind the slot's entrance, turn it along the slot and
    line the tip up with the channel (a few tries), push it through 3 cm a step, correcting its line, until the
    bar is out of the far end (the shaft points to the middle of the table: the slot's far end from the stick)."""
    model, data = p.env.model, p.env.data
    slot, half = np.asarray(info["slot"]["pos"], float), float(info["slot"]["half_length"])
    stick, bar = info["target"], body_id(model, info["goal_object"])
    tip, direction, handle = stick_frame(p, stick)
    sign = 1.0 if direction[1] >= 0 else -1.0  # the bar leaves at the end sign * y
    yaw = np.arctan2(direction[1], direction[0]) + np.pi  # the grip's axis from the thumb in front to the fingers
    thickness = 2 * STICK_HANDLE.size[1]
    closed = thickness - p.grip.squeeze  # the grip's own squeeze: half or 1.5 times it held worse
    opened = p.opening(thickness)
    # the handle's middle, or higher where the fingers reach further past the grip's centre: clear of the table
    depth = max(p.grip.depth_at(opened), p.grip.depth_at(closed))
    height = max(float(handle[2]), float(p.points(stick)[:, 2].min()) + depth + 0.002)
    # the wrist where the tips' midpoint is on the handle's middle at an aperture of its thickness, from above it
    # on, then close with the wrist still (the DexH13's fingers close, its thumb stays: placed for the squeeze's
    # aperture, the closing grip pushed the stick 2.5 cm and turned it 20 degrees; placed for the tips' surfaces
    # to come clear of it, its fingers pushed it onto the thumb and turned it 30)
    at = p.hand_at([*handle[:2], height], yaw, thickness)
    opened = p.grip.posture(opened)
    yield p.go(at.but(position=at.position + [0, 0, 0.07] + p.jitter(), fingers=opened))
    yield p.go(at.but(fingers=opened), 0.8)
    yield p.go(at.but(fingers=p.grip.posture(closed)), 0.6)
    yield p.hold(0.3)
    # carry it clear of the table where the grip presses it onto the table (the table bears over PRESSED times
    # its weight: the DexH13's thumb on the handle's top, 19-25 N; slid, the small moves lining it up bend the
    # fingers without moving it); else slide it (the human hand's pinch, 7 N: carried, the shaft's end drops);
    # docs/planner.md, "Constants"
    weight = float(model.body_subtreemass[body_id(model, stick)]) * -float(model.opt.gravity[2])
    lift = STICK_LIFT if support(model, data, stick) > PRESSED * weight else 0.0
    if lift:
        yield p.go(p.pose.but(position=p.pose.position + [0, 0, lift]), 0.4)
    # slide it back until its tip is 1.5 cm behind the lead-in's mouth (no further: the handle reaches 20 cm
    # behind the tip, the table's edge 36 cm from its middle), line it up with the channel there, push it in
    entrance = np.array([slot[0], slot[1] - sign * (half + LEAD_IN_LENGTH), 0.0])  # the lead-in's mouth
    tip, _, _ = stick_frame(p, stick)
    back = min(0.0, entrance[1] * sign - 0.015 - tip[1] * sign) * sign
    yield p.go(p.pose.but(position=p.pose.position + [0, back, 0]))
    for depth in (*[-0.01] * LINE_UP_TRIES, *np.arange(0.0, 2 * half + 0.15, 0.03)):
        if abs(data.xpos[bar][1] - slot[1]) >= half + 0.035 or not p.at_grip(stick):
            break  # out, or the stick is no longer in the hand (before, the hand followed it off the table)
        # turn the hand about the grip by as much as the shaft is off the slot's line (it turns in the grip), then
        # move it so that the tip, turned with it, is on the line: at the entrance, then 3 cm further each step
        tip, direction, _ = stick_frame(p, stick)
        turn = (np.arctan2(sign, 0.0) - np.arctan2(direction[1], direction[0]) + np.pi) % (2 * np.pi) - np.pi
        yaw += turn
        centre = p.grip_centre()
        tip = centre + rotation_about(UP, turn) @ (tip - centre)
        aim = entrance + [0.0, sign * depth, 0.0]
        step = np.array([aim[0] - tip[0], aim[1] - tip[1] if depth < 0 else sign * 0.03, 0.0])
        if depth == 0:  # into the lead-in and down onto the table as it goes (lowered first, then pushed: worse)
            step[2] = -lift
        if depth < 0 and np.linalg.norm(step) < LINED_UP and abs(turn) < np.radians(2):
            continue  # lined up at the entrance
        seconds = max(0.9, np.linalg.norm(step) / CARRY_SPEED, abs(turn)) if depth < 0 else max(0.3, abs(turn))
        yield p.go(p.hand_at(centre + step, yaw), seconds)
    yield p.hold(0.5)


PLANS = {
    "grasp_single": pick_and_place,
    "box_doll": pick_and_place,
    "grasp_multi": pick_all,
    "move_bottle": move_bottle,
    "stack_bottle": stack_bottle,
    "push_cube": push_cube,
    "press_button": press_button,
    "pour_water": pour_water,
    "tool_use": tool_use,
}
