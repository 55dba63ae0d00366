"""Which of the paper's Table 1 orderings hold in our numbers, decided from the 95% intervals and written as a
sentence: nobody writes it by hand.

A row is *better* than another in a cell (split, metric; lower is better) when its interval lies wholly below
the other's, *worse* when wholly above, and *comparable* when the intervals overlap. An ordering holds on a split
when it holds in all three metrics there."""

from __future__ import annotations

from dataclasses import dataclass

HOLD_STILL = "hold still"
METRICS = ("d_h-o", "MPJPE", "MWTE")


@dataclass(frozen=True)
class Ordering:
    """A claim of the paper: every (a, b) pair stands in ``relation`` (a is better than b, or comparable)."""

    text: str
    pairs: tuple[tuple[str, str], ...]
    relation: str  # "better" | "comparable"


ORDERINGS = (
    Ordering("VITRA and w/o OmniShare are comparable", (("VITRA", "w/o OmniShare"),), "comparable"),
    Ordering("w/o Adv is better than w/o OmniShare", (("w/o Adv", "w/o OmniShare"),), "better"),
    Ordering("Ours is best", tuple(("Ours", r) for r in ("VITRA", "w/o OmniShare", "w/o Adv")), "better"),
    Ordering(
        "every model is better than holding still",
        tuple((r, HOLD_STILL) for r in ("VITRA", "w/o OmniShare", "w/o Adv", "Ours")),
        "better",
    ),
)


def relation(a: tuple[float, float], b: tuple[float, float]) -> str:
    """'better' | 'worse' | 'comparable' of interval a = (low, high) against b, lower being better."""
    if a[1] < b[0]:
        return "better"
    if a[0] > b[1]:
        return "worse"
    return "comparable"


def check(cells: dict[str, dict[str, dict[str, tuple[float, float]]]]) -> list[dict]:
    """Per ordering, the splits it holds on and the cells where it does not. ``cells``: row -> split -> metric
    -> (low, high) interval."""
    splits = list(next(iter(cells.values())))
    results = []
    for ordering in ORDERINGS:
        failing = {
            split: [
                m
                for m in METRICS
                if any(relation(cells[a][split][m], cells[b][split][m]) != ordering.relation for a, b in ordering.pairs)
            ]
            for split in splits
        }
        results.append(
            {
                "ordering": ordering.text,
                "holds_on": [s for s in splits if not failing[s]],
                "fails_in": {s: f for s, f in failing.items() if f},
            }
        )
    return results


def sentence(results: list[dict], splits: list[str]) -> str:
    """One sentence over the orderings: on which splits each holds, and where it fails."""
    parts = []
    for r in results:
        if len(r["holds_on"]) == len(splits):
            where = "holds on both splits" if len(splits) == 2 else "holds on every split"
        elif r["holds_on"]:
            where = f"holds on {', '.join(r['holds_on'])} only"
        else:
            where = "holds on neither split" if len(splits) == 2 else "holds on no split"
        fails = "; ".join(f"{s}: {', '.join(m)}" for s, m in r["fails_in"].items())
        parts.append(f"{r['ordering']}: {where}" + (f" (not in {fails})" if fails else ""))
    return "Of the paper's orderings (by the 95% intervals), " + "; ".join(parts) + "."
