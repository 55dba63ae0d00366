"""advdex-eval replay, as the README pipes it: a demonstration's recorded commands, played back from its own
initial state, succeed again; a store without simulated origins is refused with one line."""

from __future__ import annotations

import json

from tests.conftest import invoke, shell

from advdex_eval.cli import main
from jaas_map.cli import main as jaas_map


def test_a_demo_s_commands_replay_to_success(tmp_path):
    result = shell(
        "advdex-eval demos --embodiment dexh13 --task press_button -n 1 --image-size 16 --out d --quiet "
        "| jaas-map --from dexh13 --out s.zarr --quiet | advdex-eval replay --json --quiet",
        tmp_path,
        check=True,
    )
    summary = json.loads(result.stdout)
    assert summary["overall"]["n_trials"] == 1 and summary["overall"]["n_success"] == 1
    assert summary["settings"]["grasp_margin"] == 0.0  # recorded commands: no margin by default


def test_a_store_without_simulated_origins_is_refused(tmp_path):
    examples = invoke(jaas_map, "example", "dexh13", "--out", tmp_path / "ex", "-n", "1", "--frames", "8").stdout
    assert invoke(jaas_map, "--from", "dexh13", "--out", tmp_path / "s.zarr", stdin=examples).code == 0
    result = invoke(main, "replay", tmp_path / "s.zarr")
    assert result.one_line_error
    assert "no episode records a simulated initial state" in result.stderr and "Traceback" not in result.stderr


def test_a_human_demo_replayed_on_the_dexh13_through_its_fingertips_lifts_its_object_into_the_box(tmp_path):
    # the third of the first three human grasp_single demonstrations: one tiny scene, as a user pipes it
    result = shell(
        "advdex-eval demos --embodiment mano --task grasp_single -n 3 --image-size 16 --out d --quiet > /dev/null && "
        "jaas-map --from mano d/grasp_single-0002.npz --out s.zarr --quiet "
        "| advdex-eval replay --embodiment dexh13 --finger-map fingertips --json --quiet",
        tmp_path,
        check=True,
    )
    summary = json.loads(result.stdout)
    assert summary["settings"]["finger_map"] == "fingertips"
    assert summary["overall"]["n_trials"] == 1 and summary["overall"]["n_success"] == 1
    slots = shell(
        "advdex-eval replay s.zarr --embodiment dexh13 --finger-map slots --out r --json --quiet", tmp_path, check=True
    )
    assert json.loads(slots.stdout)["overall"]["n_success"] == 0  # slot for slot, its fingers miss the object
