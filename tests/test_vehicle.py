"""The vehicle example: its parameters and laws in closed form, the bogie drive against the
python-control loop of the design, the SSP package, and the wet-rail run on libcosim against
the fmpy master (docs/vehicle.md)."""

from __future__ import annotations

import json
import math
import zipfile

import numpy as np
import pytest

from wheelset_model.analysis.drive_loop import AntiSlipController, DriveParameters, drive_statespace
from wheelset_model.errors import WheelsetError
from wheelset_model.units import kmh_to_ms
from wheelset_model.vehicle.body import CarBody
from wheelset_model.vehicle.drive import BogieDrive, DriveLine
from wheelset_model.vehicle.parameters import GRAVITY, VehicleParameters, WetPatch, davis_coefficients

CONTROLLER = AntiSlipController(2.6e4, 1.1e-2, 86.0, 1.5e-3, 2 * math.pi * 66.0, 0.08, 0.3,
                                lead_zero=2e-3, lead_pole=1e-3, high_notch_frequency=1000.0,
                                high_notch_zero_damping=0.3, high_notch_pole_damping=0.5)


def test_davis_resistance_equals_the_formula_in_its_own_units():
    """a + b·v + c·v² [N] at 30 mph equals Davis's R = 1.3 + 29/w + b V + C A V²/(w n)
    [lbf per short ton] computed in pounds, tons and mph."""
    mass, axles, area = 81.5e3, 4, 110.0
    a, b, c = davis_coefficients(mass, axles, area, 0.03, 0.0024)
    tons = mass / 907.18474
    w, V = tons / axles, 30.0
    R_lbf = tons * (1.3 + 29 / w + 0.03 * V + 0.0024 * area * V * V / (w * axles))
    v = V * 0.44704
    assert a + b * v + c * v * v == pytest.approx(R_lbf * 4.4482216152605, rel=1e-12)
    p = VehicleParameters()
    assert p.resistance(kmh_to_ms(30)) == pytest.approx(9946.8, rel=1e-4)  # docs/vehicle.md


def test_traction_characteristic_and_ramp():
    p = VehicleParameters()
    base = p.power / p.tractive_effort  # 21.3 m/s
    assert p.tractive_effort_at(0.9 * base) == p.tractive_effort
    assert p.tractive_effort_at(2 * base) == pytest.approx(p.tractive_effort / 2)
    assert p.axle_torque_demand(5.0) == pytest.approx(300e3 * 0.5 / 4)
    assert p.axle_torque_demand(5.0, 0.25) == pytest.approx(0.25 * 300e3 * 0.5 / 4)
    assert p.mass == pytest.approx(8e5 / GRAVITY + 400e3)


def test_car_body_against_closed_form():
    """Constant force, constant resistance: v and x polynomial in t (RK4 exact); quadratic
    resistance alone: v = v0 / (1 + c v0 t / m)."""
    p = VehicleParameters(resistance_b=0.0, resistance_c=0.0, trailing_mass=0.0)
    body = CarBody(p, 5.0)
    F, t = 2.0e5, 0.0
    for _ in range(37):
        body.step(F, 0.0037)
        t += 0.0037
    acc = (F - p.resistance_a) / p.mass
    assert body.v == pytest.approx(5.0 + acc * t, rel=1e-13)
    assert body.x == pytest.approx(5.0 * t + 0.5 * acc * t * t, rel=1e-12)
    q = VehicleParameters(resistance_a=0.0, resistance_b=0.0, resistance_c=500.0)
    body = CarBody(q, 30.0)
    for _ in range(200):
        body.step(0.0, 0.05)
    assert body.v == pytest.approx(30.0 / (1 + 500.0 * 30.0 * 10.0 / q.mass), rel=1e-12)


def test_rail_condition_under_each_axle():
    body = CarBody(VehicleParameters(), 5.0, WetPatch(start=10.0, length=5.0, scale=0.4))
    body.x = 12.0  # axles at 12, 9, 2.1, -0.9 m
    assert body.adhesion_scales() == (0.4, 1.0, 1.0, 1.0)
    body.x = 20.0  # 20, 17, 10.1, 7.1
    assert body.adhesion_scales() == (1.0, 1.0, 0.4, 1.0)
    with pytest.raises(WheelsetError, match="patch_scale = 2.0"):
        WetPatch(scale=2.0).check()
    with pytest.raises(WheelsetError, match="axle_positions"):
        VehicleParameters(axle_positions=(0.0, 3.0, 2.0, 9.0)).check()


@pytest.mark.parametrize("controller", [None, CONTROLLER])
def test_drive_line_equals_the_python_control_loop(controller):
    """DriveLine (inputs Ω_w = v·Δs/r, w_L, T_d) against control.interconnect of the design's
    drive and controller models (inputs Δs, w_L, T_d) at 30 km/h: the frequency responses to
    the coupling torque agree once Ω_w = v·Δs/r."""
    import control

    v, r = kmh_to_ms(30.0), 0.5
    line = DriveLine.of(DriveParameters(), controller, r)
    drive = drive_statespace(DriveParameters(), v, r)
    if controller is None:
        sys_ = control.ss(drive.A, drive.B[:, [0, 2]], drive.C, drive.D[:, [0, 2]])  # T_e = 0
        scale = [v / r, 1.0]
        cols = [0, 2]
    else:
        k = controller.statespace(v, r)
        sys_ = control.interconnect(
            [drive, k], inplist=[["drive.slip_deviation", "controller.slip_deviation"],
                                 "controller.wheel_longitudinal_left", "drive.torque_disturbance"],
            outlist=["drive.torque"], connections=[["drive.motor_torque", "controller.motor_torque"]])
        scale, cols = [v / r, 1.0, 1.0], [0, 1, 2]
    ours = control.ss(line.A, line.B[:, cols], line.C, line.D[:, cols])
    w = np.array([0.3, 7.0, 60.0, 500.0, 2.0e3])
    got = np.array([ours(1j * x) for x in w])[:, 0, :] * np.array(scale)
    ref = np.array([sys_(1j * x) for x in w])[:, 0, :]
    np.testing.assert_allclose(got, ref, rtol=1e-9)


def test_bogie_drive_statics_and_exact_hold():
    """Gains 0, wheels rolling: the coupling passes the demand (static gain 1); the step map of
    one 1 ms step equals ten of 0.1 ms (exact zero-order hold, inputs held)."""
    d = BogieDrive(DriveParameters(), None, 0.5)
    u = d.inputs((0.0, 0.0), (0.0, 0.0), 10.0, 1000.0)
    for _ in range(3000):
        d.step(u, 1e-3)
    np.testing.assert_allclose(d.torques(u), [1000.0, 1000.0], rtol=1e-9)
    a, b = BogieDrive(DriveParameters(), CONTROLLER, 0.5), BogieDrive(DriveParameters(), CONTROLLER, 0.5)
    u = a.inputs((0.004, 0.01), (1e-5, -2e-5), 8.0, 2.0e4)
    a.step(u, 1e-3)
    for _ in range(10):
        b.step(u, 1e-4)
    np.testing.assert_allclose(a.z, b.z, rtol=1e-10, atol=1e-12 * np.abs(a.z).max())
    with pytest.raises(WheelsetError, match="sensor_filter = 0.0"):
        BogieDrive(DriveParameters(), AntiSlipController(1.0, 1e-2, 1.0, 1e-3, 400.0, 0.1, 0.2,
                                                         sensor_filter=0.0), 0.5)


def test_controller_from_a_design_json():
    from wheelset_model.vehicle.scenario import controller_from_design

    back = AntiSlipController.from_dict(CONTROLLER.to_dict())
    for f in ("speed_gain", "notch_frequency", "lead_zero", "high_notch_zero_damping"):
        assert getattr(back, f) == pytest.approx(getattr(CONTROLLER, f), rel=1e-15)
    other = CONTROLLER.scaled(2.0)
    data = {"controller": {"bands": [
        {**CONTROLLER.to_dict(), "switch_speeds_kmh": [None, 55.0]},
        {**other.to_dict(), "switch_speeds_kmh": [55.0, None]}]}}
    assert controller_from_design(data, kmh_to_ms(20)).speed_gain == CONTROLLER.speed_gain
    assert controller_from_design(data, kmh_to_ms(60)).speed_gain == other.speed_gain
    with pytest.raises(WheelsetError, match="controller.bands: missing"):
        controller_from_design({"worst_damping": 0.05}, 5.0)


# -- the FMUs, the SSP package and the runs ----------------------------------------------------

fmpy = pytest.importorskip("fmpy")


@pytest.fixture(scope="module")
def vehicle_fmus(tmp_path_factory):
    from wheelset_model.vehicle.scenario import build_vehicle_fmus

    return build_vehicle_fmus(tmp_path_factory.mktemp("vehicle_fmus"))


@pytest.fixture(scope="module")
def designed():
    """The drives' controller: a design on a small grid through 10 and 40 km/h (the tests of
    the co-simulation use the same), the band of the scenario's 20 km/h."""
    from wheelset_model.analysis.antislip_design import design_antislip, fmu_linear_model

    d = design_antislip(fmu_linear_model(preset="full"), np.array([0.006, 0.014, 0.03]),
                        kmh_to_ms(np.array([10.0, 40.0])))
    assert d.meets_requirements
    return d.schedule.at(kmh_to_ms(20.0))


def test_ssp_package_is_valid_and_complete(vehicle_fmus, tmp_path):
    from fmpy.ssp.ssd import read_ssd

    from wheelset_model.vehicle.scenario import vehicle_system
    from wheelset_model.vehicle.ssp import write_ssp

    ssp = write_ssp(vehicle_system(vehicle_fmus, CONTROLLER), tmp_path / "Vehicle.ssp")
    ssd = read_ssd(str(ssp), validate=True)  # the standard's schemas
    names = sorted(c.name for c in ssd.system.elements)
    assert names == ["body", "drive_1", "drive_2"] + [f"wheelset_{i}" for i in range(1, 5)]
    assert len(ssd.system.connections) == 4 * 7 + 2 * 2
    with zipfile.ZipFile(ssp) as z:  # one copy of each FMU, a parameter set per instance
        fmus = [n for n in z.namelist() if n.endswith(".fmu")]
        assert sorted(fmus) == ["resources/BogieDrive.fmu", "resources/CarBody.fmu",
                                "resources/WheelsetRailNative.fmu"]
        ssv = z.read("resources/drive_1.ssv").decode()
        assert 'name="K_speed"' in ssv and repr(CONTROLLER.speed_gain) in ssv
    units = {u.name for u in ssd.units}
    assert {"m/s", "N", "N.m", "1"} <= units


def test_ssp_refuses_a_wrong_connection(vehicle_fmus, tmp_path):
    from dataclasses import replace

    from wheelset_model.vehicle.scenario import vehicle_system
    from wheelset_model.vehicle.ssp import write_ssp

    sys_ = vehicle_system(vehicle_fmus, None)
    bad = replace(sys_, connections=sys_.connections + (("body", "adhesion_force_1_left",
                                                         "wheelset_1", "v"),))
    with pytest.raises(WheelsetError, match="body.adhesion_force_1_left is input, must be an output"):
        write_ssp(bad, tmp_path / "bad.ssp")


def _peaks_agree(a: dict, b: dict) -> float:
    worst = 0.0
    for k, x in a.items():
        if k in ("error", "time"):
            continue
        x, y = np.asarray(x), np.asarray(b[k])
        assert x.shape == y.shape, k
        peak = np.abs(x).max()
        if peak:
            worst = max(worst, np.abs(x - y).max() / peak)
    return worst


def test_wet_rail_with_control_libcosim_equals_fmpy(vehicle_fmus, designed, tmp_path):
    """3 s from 20 km/h, the leading axle on the patch from about 2.3 s: no slip runs away, the
    train accelerates, the wet axle slips more; libcosim (from_ssp_file) and the fmpy master
    agree to 1e-9 of each signal's peak."""
    from wheelset_model.vehicle.scenario import run_vehicle, summarise, wet_rail

    run = wet_rail(tmp_path, designed, stop_time=3.0, fmus=vehicle_fmus)
    assert not run.runaway and run.message is None and run.stop_time == pytest.approx(3.0)
    rec = run.record
    wet = np.asarray(rec["wheelset_1.adhesion_scale"]) < 1.0
    assert wet.any() and not wet[: len(wet) // 2].any()  # the patch is met during the run
    assert rec["wheelset_2.adhesion_scale"][-1] == 0.4  # 3 m behind: on it too
    s1 = np.abs(rec["wheelset_1.slip_left"])
    assert s1[wet].max() > 3 * s1[~wet][-100:].max()  # wet: far more slip, held
    assert run.speed_end > run.speed_start + 1.0
    fm = summarise(run_vehicle(tmp_path / "Vehicle.ssp", 3.0, "fmpy"), run.speed_start, True)
    assert _peaks_agree(rec, fm.record) <= 1e-9


def test_wet_rail_without_control_runs_away(vehicle_fmus, tmp_path):
    from wheelset_model.vehicle.scenario import wet_rail

    run = wet_rail(tmp_path, None, stop_time=3.0, fmus=vehicle_fmus)
    assert run.runaways == (True, False, False, False)
    assert "slip run-away" in run.message and run.stop_time < 3.0
    d = run.to_dict()
    assert set(d) >= {"axles", "runaway", "speed_start_kmh", "speed_end_kmh", "stop_time"}
    assert [a["name"] for a in d["axles"]] == [f"wheelset_{i}" for i in range(1, 5)]
    assert d["runaway"] is True and d["speed_start_kmh"] == pytest.approx(20.0)


def test_vehicle_fmus_refuse_bad_parameters(vehicle_fmus):
    from fmpy.fmi1 import FMICallException

    for fmu, name, value, message in (
            (vehicle_fmus["body"], "patch_scale", 2.0, "patch_scale = 2.0"),
            (vehicle_fmus["body"], "trailing_mass", -1.0, "trailing_mass = -1.0"),
            (vehicle_fmus["drive"], "tau_sensor", 0.0, "tau_sensor = 0.0"),
            (vehicle_fmus["drive"], "v", 0.0, "refused: v <= 0: inputs must be finite, v > 0")):
        msgs = []
        with pytest.raises(FMICallException):
            fmpy.simulate_fmu(str(fmu), stop_time=0.01, step_size=1e-3,
                              start_values={name: value},
                              logger=lambda e, i, s, c, m: msgs.append(m.decode()))
        assert any(message in m for m in msgs), msgs


def test_cli_vehicle_errors_and_json(vehicle_fmus, tmp_path, capsys, monkeypatch):
    import wheelset_model.vehicle.scenario as scenario
    from wheelset_model.cli.main import main

    # the FMUs of the fixture (their build is tested there), not built again
    monkeypatch.setattr(scenario, "build_vehicle_fmus", lambda out, **kw: vehicle_fmus)

    assert main(["vehicle", "--stop-time", "-1", "--out", str(tmp_path)]) == 2
    assert "--stop-time = -1.0 s: must be > 0" in capsys.readouterr().err
    assert main(["vehicle", "--stop-time", "0.0105", "--out", str(tmp_path)]) == 2
    assert "must be a multiple of --step" in capsys.readouterr().err
    assert main(["vehicle", "--controller", str(tmp_path / "none.json"),
                 "--out", str(tmp_path)]) == 2
    assert "not a readable JSON file" in capsys.readouterr().err
    (tmp_path / "design.json").write_text(json.dumps({"controller": {"bands": [
        {**CONTROLLER.to_dict(), "switch_speeds_kmh": [None, None]}]}}))
    assert main(["vehicle", "--controller", str(tmp_path / "design.json"), "--stop-time", "0.5",
                 "--json", "--out", str(tmp_path / "run")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["runaway"] is False and out["stop_time"] == pytest.approx(0.5)
    assert (tmp_path / "run" / "Vehicle.ssp").is_file() and (tmp_path / "run" / "vehicle.png").is_file()


def test_the_python_wheelset_fmu_runs_in_the_vehicle_as_the_native(vehicle_fmus, wheelset_fmu,
                                                                    tmp_path):
    """The vehicle with the pythonfmu wheelset FMU (its fast discretisation) in place of the
    native one: the same records to 1e-5 of each signal's peak (the two FMUs' agreement
    bound) over the first 50 ms, the demand ramping up."""
    from wheelset_model.vehicle.scenario import run_vehicle, vehicle_system
    from wheelset_model.vehicle.ssp import write_ssp

    recs = {}
    for k, ws in (("native", vehicle_fmus["wheelset"]), ("python", wheelset_fmu)):
        ssp = write_ssp(vehicle_system({**vehicle_fmus, "wheelset": ws}, CONTROLLER,
                                       stop_time=0.05), tmp_path / f"{k}.ssp")
        recs[k] = run_vehicle(ssp, 0.05)
        assert recs[k]["error"] is None
    assert np.abs(recs["native"]["wheelset_1.slip_left"]).max() > 1e-4  # the wheels slip
    assert _peaks_agree(recs["native"], recs["python"]) <= 1e-5
