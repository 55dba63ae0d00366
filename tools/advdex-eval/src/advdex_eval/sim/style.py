"""What the simulated embodiments look like and how stiffly they are driven: appearance, fingertip contact and
position-actuator gains. These are simulation choices; the kinematics (frames, limits, masses, joint dynamics)
come from the descriptions alone."""

from __future__ import annotations

from dataclasses import dataclass

from advdex_common.errors import InputError

# Skin tones (linear-ish sRGB), light to dark, for rendering human demonstrations with some variety.
SKIN_TONES = ((0.94, 0.78, 0.66), (0.86, 0.65, 0.52), (0.67, 0.47, 0.35), (0.45, 0.31, 0.23))
# Fingertips and gripper pads (rubber, tactile skin): more sliding friction than the MuJoCo default 1, and
# torsional friction (condim 4) so that a two-finger pinch resists the object spinning about the contact normal.
FINGERTIP_CONTACT = {"condim": "4", "friction": "1.5 0.02 0.0001"}


@dataclass(frozen=True)
class Style:
    """Materials (name -> MJCF attributes), the material of the visual geoms and of the fingertip ones, and the
    position-actuator gains kp (N m/rad or N/m) and kv (N m s/rad or N s/m)."""

    materials: dict[str, dict[str, str]]
    body: str
    tip: str
    kp: float
    kv: float


def _rgba(rgb, alpha: float = 1.0) -> str:
    return " ".join(f"{c:g}" for c in (*rgb, alpha))


def style(embodiment: str, skin_tone: int = 0) -> Style:
    """The style of one embodiment; ``skin_tone`` picks one of SKIN_TONES (human hand only)."""
    if embodiment == "mano":
        if not 0 <= skin_tone < len(SKIN_TONES):
            raise InputError(f"skin_tone must be in 0..{len(SKIN_TONES) - 1}, got {skin_tone}")
        skin = {"rgba": _rgba(SKIN_TONES[skin_tone]), "specular": "0.15", "shininess": "0.2"}
        return Style({"skin": skin}, "skin", "skin", kp=3.0, kv=0.03)
    if embodiment == "dexh13":
        grey = {"rgba": "0.62 0.64 0.67 1", "specular": "0.4", "shininess": "0.4"}
        pad = {"rgba": "0.12 0.12 0.13 1", "specular": "0.1", "shininess": "0.1"}
        return Style({"robot_grey": grey, "tactile_pad": pad}, "robot_grey", "tactile_pad", kp=3.0, kv=0.05)
    if embodiment == "gripper":
        metal = {"rgba": "0.72 0.74 0.78 1", "specular": "0.9", "shininess": "0.9"}
        rubber = {"rgba": "0.08 0.08 0.08 1", "specular": "0.1", "shininess": "0.1"}
        return Style({"metal": metal, "rubber": rubber}, "metal", "rubber", kp=1000.0, kv=20.0)
    raise InputError(f"no simulation style for embodiment {embodiment!r}")
