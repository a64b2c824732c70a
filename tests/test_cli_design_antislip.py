"""``wheelset design-antislip``: JSON contract and bad input."""

import json

import pytest

pytest.importorskip("control")

from wheelset_model.cli.main import main  # noqa: E402


def test_json_contract_on_a_small_grid(capsys):
    rc = main(["design-antislip", "--s0-range", "0.014", "0.03", "--speed-range-kmh", "10", "40",
               "--grid", "2", "2", "--json"])
    out = json.loads(capsys.readouterr().out)
    for key in ("controller", "worst_damping", "worst_point", "gain_margin_db",
                "phase_margin_deg"):
        assert key in out
    assert set(out["worst_point"]) == {"s0", "speed_kmh"}
    assert out["worst_point"]["s0"] in (0.014, 0.03)
    assert out["worst_point"]["speed_kmh"] == pytest.approx(10.0) or \
        out["worst_point"]["speed_kmh"] == pytest.approx(40.0)
    assert rc == (0 if out["requirements_met"] else 1)
    assert out["requirements_met"], out
    assert out["worst_damping"] >= 0.05
    assert out["gain_margin_db"] >= 6 and out["phase_margin_deg"] >= 30
    assert out["controller"]["K_speed"] > 0 and "activation" in out["controller"]
    # the schedule: one band per grid speed here (2 speeds, at most 2 bands), each with its gains
    bands = out["controller"]["bands"]
    assert [b["speed_kmh"] for b in bands] == [[10.0, 10.0], [40.0, 40.0]]
    assert bands[0]["switch_speeds_kmh"] == [None, 25.0] and bands[1]["K_speed"] > 0
    assert bands[0]["K_speed"] == out["controller"]["K_speed"]
    # the design's time and the machine's unit, measured in the same process (issue contract)
    assert 0 < out["eigh_seconds"] < out["seconds"] < 600


@pytest.mark.parametrize("argv, field", [
    (["--s0-range", "0.03", "0.01"], "--s0-range"),
    (["--s0-range", "0.5", "1.5"], "--s0-range"),
    (["--speed-range-kmh", "0.5", "40"], "--speed-range-kmh"),
    (["--grid", "1", "5"], "--grid"),
    (["--speed-bands", "0"], "--speed-bands"),
    (["--workers", "0"], "--workers"),
])
def test_bad_input_exits_2_naming_the_field(capsys, argv, field):
    rc = main(["design-antislip", *argv])
    err = capsys.readouterr().err
    assert rc == 2 and field in err and "Traceback" not in err


def test_the_design_is_the_same_whatever_the_number_of_workers(capsys):
    argv = ["design-antislip", "--s0-range", "0.014", "0.03", "--speed-range-kmh", "10", "40",
            "--grid", "2", "2", "--json", "--points"]
    runs = []
    for workers in ("1", "2"):
        main(argv + ["--workers", workers])
        out = json.loads(capsys.readouterr().out)
        out.pop("seconds"), out.pop("eigh_seconds")
        runs.append(out)
    assert runs[0] == runs[1]
