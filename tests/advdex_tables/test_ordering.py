"""The ordering sentence of Table 1 follows the numbers it is given (advdex_tables.ordering)."""

from advdex_tables import ordering

SPLITS = ("OmniShare-Unseen", "HOI4D")


def table(intervals: dict[str, tuple[float, float]], hoi4d: dict[str, tuple[float, float]] | None = None) -> dict:
    """row -> split -> metric -> interval; the same interval in every metric of a split."""
    hoi4d = hoi4d or intervals
    return {
        row: {
            split: dict.fromkeys(ordering.METRICS, (hoi4d if split == "HOI4D" else intervals)[row]) for split in SPLITS
        }
        for row in intervals
    }


THE_PAPERS = {  # every ordering of the paper holds
    "hold still": (20.0, 24.0),
    "VITRA": (14.0, 17.0),
    "w/o OmniShare": (15.0, 18.0),
    "w/o Adv": (6.0, 8.0),
    "Ours": (2.0, 4.0),
}


def holds_on(cells: dict) -> dict[str, list[str]]:
    return {r["ordering"]: r["holds_on"] for r in ordering.check(cells)}


def test_every_ordering_holds_when_the_numbers_say_so():
    result = ordering.check(table(THE_PAPERS))
    assert all(r["holds_on"] == list(SPLITS) and not r["fails_in"] for r in result)
    text = ordering.sentence(result, list(SPLITS))
    assert text.count("holds on both splits") == 4 and "not in" not in text


def test_overlapping_intervals_are_comparable_not_better():
    numbers = {**THE_PAPERS, "w/o Adv": (13.0, 15.5)}  # overlaps w/o OmniShare (15-18): not better
    got = holds_on(table(numbers))
    assert got["w/o Adv is better than w/o OmniShare"] == []
    assert got["Ours is best"] == list(SPLITS) and got["VITRA and w/o OmniShare are comparable"] == list(SPLITS)


def test_a_split_where_vitra_is_clearly_better_breaks_comparable_there_only():
    hoi4d = {**THE_PAPERS, "VITRA": (9.0, 10.0)}
    result = ordering.check(table(THE_PAPERS, hoi4d))
    comparable = next(r for r in result if r["ordering"].startswith("VITRA"))
    assert comparable["holds_on"] == ["OmniShare-Unseen"]
    assert comparable["fails_in"] == {"HOI4D": list(ordering.METRICS)}
    text = ordering.sentence(result, list(SPLITS))
    assert (
        "VITRA and w/o OmniShare are comparable: holds on OmniShare-Unseen only (not in HOI4D: d_h-o, MPJPE, MWTE)"
        in text
    )


def test_one_metric_failing_is_named():
    cells = table(THE_PAPERS)
    cells["Ours"]["HOI4D"]["MWTE"] = (7.0, 9.0)  # overlaps w/o Adv's 6-8 in that cell only
    result = {r["ordering"]: r for r in ordering.check(cells)}
    assert result["Ours is best"]["fails_in"] == {"HOI4D": ["MWTE"]}
    assert "Ours is best: holds on OmniShare-Unseen only (not in HOI4D: MWTE)" in ordering.sentence(
        list(result.values()), list(SPLITS)
    )


def test_a_model_worse_than_holding_still_breaks_the_last_ordering():
    numbers = {**THE_PAPERS, "VITRA": (25.0, 30.0)}
    got = holds_on(table(numbers))
    assert got["every model is better than holding still"] == []
    assert "every model is better than holding still: holds on neither split" in ordering.sentence(
        ordering.check(table(numbers)), list(SPLITS)
    )


def test_relation():
    assert ordering.relation((1, 2), (3, 4)) == "better"
    assert ordering.relation((3, 4), (1, 2)) == "worse"
    assert ordering.relation((1, 3), (2, 4)) == "comparable"
