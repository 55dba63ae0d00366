"""Kinematic trees -> MJCF in MuJoCo Menagerie style, and the hand models of the three embodiments.

One MuJoCo body per link; a chain of joints through massless, geom-less links with no offset between them (the
canonical hand's x, y, z hinges) becomes joints of one body, applied in order (= intrinsic XYZ). Fixed leaf links
without geoms (fingertip frames) become sites. The wrist floats: the root body has a free joint and follows the
mocap body WRIST_TARGET through the weld WRIST_WELD. See docs/sim-models.md.
"""

from __future__ import annotations

import functools
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from advdex_common.description import Geom, Joint, KinematicTree, Link
from advdex_eval.sim.rates import TIMESTEP
from advdex_eval.sim.style import FINGERTIP_CONTACT, Style, style
from advdex_eval.sim.trees import hand_description

WRIST_TARGET = "wrist_target"  # mocap body the wrist is welded to
WRIST_JOINT = "wrist_free"  # the root body's free joint
WRIST_WELD = "wrist_weld"
# Friction: elliptic cones, their friction constraints 10 times as stiff as the normal ones (impratio). Under the
# default pyramidal cones and impratio 1 the soft contacts crept: a tapered object slid down out of a pinch whose
# pads' friction (1.5) is well over its sides' slope (0.51); docs/planner.md, "Success"
IMPRATIO = 10.0
# Weld: 10 ms time constant (5 physics steps), critically damped, and a stiff impedance: a 10 Hz target moving
# 0.3 m/s is followed to 0.1 mm at each control step; a 1 kg hand sags 0.02 mm and 0.1 degree under gravity
# (docs/sim-models.md; MuJoCo's default 0.02 s and solimp 0.9-0.95 let it sag 2 degrees).
WELD_SOLREF, WELD_SOLIMP = (0.01, 1.0), (0.95, 0.99, 0.001)
# Passive couplings: stiffer than MuJoCo's default (0.02 s), as Menagerie's Franka finger equality.
COUPLING_SOLREF, COUPLING_SOLIMP = (0.005, 1.0), (0.95, 0.99, 0.001)
VISUAL_GROUP, COLLISION_GROUP = 2, 3
_DYNAMICS = {"damping": "damping", "armature": "armature", "frictionloss": "friction"}  # MJCF <- Joint field


def _numbers(values) -> str:
    return " ".join(f"{float(v) + 0.0:.10g}" for v in values)


def _pose(xyz, rpy) -> dict[str, str]:
    """pos / quat attributes of a frame given as URDF xyz / rpy (identity parts left out)."""
    attributes = {"pos": _numbers(xyz)} if np.any(xyz) else {}
    if np.any(rpy):
        quat = Rotation.from_euler("xyz", rpy).as_quat(scalar_first=True)
        attributes["quat"] = _numbers(np.where(np.abs(quat) < 1e-12, 0.0, quat))  # no rounding residue
    return attributes


def _size(geom: Geom) -> tuple[float, ...]:
    """MJCF sizes: half extents of a box, (radius, half length) of a capsule or cylinder."""
    if geom.type == "box":
        return tuple(np.divide(geom.size, 2))
    return geom.size if geom.type == "sphere" else (geom.size[0], geom.size[1] / 2)


def _is_frame(tree: KinematicTree, link: Link) -> bool:
    return not link.geoms and link.mass == 0 and not any(j.parent == link.name for j in tree.joints)


class _Builder:
    """Writes one tree's bodies, joints, geoms and sites, and collects what refers to them."""

    def __init__(self, tree: KinematicTree, look: Style, cls: str):
        self.tree, self.style, self.cls = tree, look, cls
        self.children = {link.name: [j for j in tree.joints if j.parent == link.name] for link in tree.links}
        self.tips = {j.parent for j in tree.joints if j.type == "fixed" and j.child.endswith("_tip")}
        moving = [j for j in tree.joints if j.type != "fixed"]
        self.joint_defaults = {k: getattr(moving[0], v) for k, v in _DYNAMICS.items()} if moving else {}
        self.body_of: dict[str, str] = {}  # link -> the body that carries it
        self.adjacent: list[tuple[str, str]] = []  # (parent body, child body)

    def fill(self, body: ET.Element, link: Link) -> None:
        """The link's inertia and geoms, then its children."""
        self.body_of[link.name] = body.get("name")
        if link.mass > 0:
            com, inertia = link.inertial()
            full = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
            ET.SubElement(body, "inertial", pos=_numbers(com), mass=_numbers([link.mass]), fullinertia=_numbers(full))
        tip = link.name in self.tips
        for geom in link.geoms:
            shape = {"type": geom.type, "size": _numbers(_size(geom)), **_pose(geom.xyz, geom.rpy)}
            if geom.visual:
                material = {"material": self.style.tip} if tip and self.style.tip != self.style.body else {}
                ET.SubElement(body, "geom", {"class": "visual", **shape, **material})
            if geom.collision:
                ET.SubElement(body, "geom", {"class": "fingertip" if tip else "collision", **shape})
        for joint in self.children[link.name]:
            child = self.tree.link(joint.child)
            if joint.type == "fixed" and _is_frame(self.tree, child):
                ET.SubElement(body, "site", name=child.name, **_pose(joint.xyz, joint.rpy))
                self.body_of[child.name] = body.get("name")
            else:
                self.add_body(body, joint)

    def add_body(self, parent: ET.Element, joint: Joint) -> None:
        """The body of ``joint``'s child, with the joints of the zero-offset chain through massless links after it."""
        chain, link = [joint], self.tree.link(joint.child)
        while joint.type != "fixed" and not link.geoms and link.mass == 0 and len(self.children[link.name]) == 1:
            following = self.children[link.name][0]
            if following.type == "fixed" or np.any(following.xyz) or np.any(following.rpy):
                break
            chain.append(following)
            link = self.tree.link(following.child)
        self.body_of |= {j.child: link.name for j in chain}
        body = ET.SubElement(parent, "body", name=link.name, **_pose(joint.xyz, joint.rpy))
        self.adjacent.append((parent.get("name"), link.name))
        for j in chain:
            if j.type != "fixed":
                ET.SubElement(body, "joint", self.joint_attributes(j))
        self.fill(body, link)

    def joint_attributes(self, joint: Joint) -> dict[str, str]:
        attributes = {"name": joint.name, "type": "hinge" if joint.type == "revolute" else "slide"}
        attributes |= {"axis": _numbers(joint.axis), "range": _numbers([joint.lower, joint.upper])}
        for key, field in _DYNAMICS.items():
            if getattr(joint, field) != self.joint_defaults[key]:
                attributes[key] = _numbers([getattr(joint, field)])
        return attributes


def _defaults(root: ET.Element, builder: _Builder) -> None:
    look = builder.style
    top = ET.SubElement(ET.SubElement(root, "default"), "default", {"class": builder.cls})
    ET.SubElement(top, "joint", {k: _numbers([v]) for k, v in builder.joint_defaults.items()})
    ET.SubElement(top, "position", kp=_numbers([look.kp]), kv=_numbers([look.kv]))
    visual = ET.SubElement(top, "default", {"class": "visual"})
    ET.SubElement(
        visual, "geom", contype="0", conaffinity="0", group=str(VISUAL_GROUP), density="0", material=look.body
    )
    collision = ET.SubElement(top, "default", {"class": "collision"})
    ET.SubElement(collision, "geom", group=str(COLLISION_GROUP), density="0")
    ET.SubElement(ET.SubElement(collision, "default", {"class": "fingertip"}), "geom", FINGERTIP_CONTACT)


def tree_to_mjcf(tree: KinematicTree, look: Style, model: str, cls: str) -> str:
    """An MJCF document of the tree with a floating, mocap-driven wrist; ``cls`` names its default class."""
    root = ET.Element("mujoco", model=model)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    option = {"timestep": _numbers([TIMESTEP]), "integrator": "implicitfast", "cone": "elliptic"}
    ET.SubElement(root, "option", option, impratio=_numbers([IMPRATIO]))
    asset = ET.SubElement(root, "asset")
    for name, attributes in look.materials.items():
        ET.SubElement(asset, "material", name=name, **attributes)
    builder = _Builder(tree, look, cls)
    _defaults(root, builder)
    world = ET.SubElement(root, "worldbody")
    ET.SubElement(world, "body", name=WRIST_TARGET, mocap="true")
    base = ET.SubElement(world, "body", name=tree.root, childclass=cls)
    ET.SubElement(base, "freejoint", name=WRIST_JOINT)
    builder.fill(base, tree.link(tree.root))
    contact = ET.SubElement(root, "contact")
    pairs = builder.adjacent + [tuple(builder.body_of[link] for link in pair) for pair in tree.exclude_contacts]
    for first, second in dict.fromkeys(pairs):
        ET.SubElement(contact, "exclude", body1=first, body2=second)
    equality = ET.SubElement(root, "equality")
    weld = {"body1": WRIST_TARGET, "body2": tree.root, "relpose": "0 0 0 1 0 0 0"}
    weld |= {"solref": _numbers(WELD_SOLREF), "solimp": _numbers(WELD_SOLIMP)}
    ET.SubElement(equality, "weld", name=WRIST_WELD, **weld)
    for joint in tree.joints:
        if joint.coupling is not None:
            coupling = joint.coupling
            ET.SubElement(
                equality,
                "joint",
                name=f"{joint.name}_coupling",
                joint1=joint.name,
                joint2=coupling.joint,
                polycoef=_numbers([coupling.offset, coupling.ratio, 0, 0, 0]),
                solref=_numbers(COUPLING_SOLREF),
                solimp=_numbers(COUPLING_SOLIMP),
            )
    actuators = ET.SubElement(root, "actuator")
    for joint in tree.actuated_joints:
        limits = {
            "ctrlrange": _numbers([joint.lower, joint.upper]),
            "forcerange": _numbers([-joint.effort, joint.effort]),
        }
        ET.SubElement(actuators, "position", {"class": cls, "name": joint.name, "joint": joint.name, **limits})
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


@functools.cache
def hand_mjcf(embodiment: str, side: str = "right", skin_tone: int = 0) -> str:
    """The MJCF document of one embodiment's hand ("mano" = human, "dexh13", "gripper") of one side (made once
    per process: 5-10 ms, and every trial's scene attaches one)."""
    return tree_to_mjcf(
        hand_description(embodiment, side), style(embodiment, skin_tone), f"{embodiment}_{side}", embodiment
    )


def hand_options(spec: mujoco.MjSpec) -> None:
    """Give a scene the hands' own physics options (timestep, integrator, friction cone), as the hands' MJCF sets
    them: attached into a scene whose options differ, a hand's are dropped with a warning."""
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone, spec.option.impratio = mujoco.mjtCone.mjCONE_ELLIPTIC, IMPRATIO


def hand_spec(embodiment: str, side: str = "right", skin_tone: int = 0) -> mujoco.MjSpec:
    """hand_mjcf as an MjSpec, ready to attach into a scene (``scene.attach(hand, prefix="right/")``)."""
    return mujoco.MjSpec.from_string(hand_mjcf(embodiment, side, skin_tone))
