"""How each embodiment's native vectors map into JAAS and out of it: the direct slot map of its mapping file
(``slots``), or, for a robot hand with a kinematic description, through fingertips (``fingertips``: the canonical
hand's pose that puts its fingertips where the robot's are, both ways; dex-retargeting's optimiser). The default
per embodiment and the figures behind it: docs/embodiments.md, "One meaning of JAAS"."""

from __future__ import annotations

import functools

from advdex_common.description import load_hand_description
from advdex_common.embodiments import Embodiment, MappedHand, get_embodiment
from advdex_common.errors import InputError

MAPPINGS = ("fingertips", "slots")
REACH_TOLERANCE = 0.005  # m: a keypoint farther than this from its target makes the frame count as unreachable
UNREACHABLE = "unreachable"  # the entry of the fingertip mapping's report: frames, and the largest distance (m)
# every embodiment maps by its slots unless asked (--finger-map fingertips): on the DexH13 the fingertip map lifts
# human demos (grasp_single 0 -> 5 and 1 of 10 on seeds 0 and 1) but costs its own demos (push_cube 10 -> 5,
# box_doll 10 -> 7 of 10) and 33 s per 200-frame episode where the slot map takes microseconds
# (docs/embodiments.md, "One meaning of JAAS")
DEFAULT_MAPPING: dict[str, str] = {}
# (canonical keypoint, robot link) pairs matched by the fingertip mapping, per robot hand
PAIRS = {
    "dexh13": (
        ("thumb_tip", "thumb_tip"),
        ("index_tip", "index_tip"),
        ("middle_tip", "middle_tip"),
        ("ring_tip", "ring_tip"),
    ),
}


def mapping_for(embodiment: str, mapping: str | None = None) -> str:
    """The mapping an embodiment uses: ``mapping`` when given and possible, else its default; InputError
    otherwise."""
    if mapping is None:
        return DEFAULT_MAPPING.get(embodiment, "slots")
    if mapping not in MAPPINGS:
        raise InputError(f"unknown mapping {mapping!r}; expected one of {', '.join(MAPPINGS)}")
    if mapping == "fingertips" and embodiment not in PAIRS:
        raise InputError(
            f"the fingertip mapping needs a robot hand with a kinematic description ({', '.join(PAIRS)}); "
            f"{embodiment} maps by its slots"
        )
    return mapping


def mapped_embodiment(embodiment: str, mapping: str | None = None) -> Embodiment:
    """``embodiment`` (a name of ``get_embodiment``) mapped by ``mapping`` [its default]; the same object for the
    same arguments (building the solvers loads the hand's URDF)."""
    return _mapped(embodiment, mapping_for(embodiment, mapping))


@functools.cache
def _mapped(embodiment: str, mapping: str) -> Embodiment:
    from advdex_retarget.fingertips import FingertipHand

    slots = get_embodiment(embodiment)
    if mapping == "slots":
        return slots
    assert isinstance(slots, MappedHand)
    return FingertipHand(slots, load_hand_description(embodiment), PAIRS[embodiment])
