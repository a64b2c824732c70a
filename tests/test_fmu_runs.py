"""The WheelsetRail FMU under fmpy: results, errors, state, instances, reset, the example."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402

from conftest import FmuInstance as Fmu  # noqa: E402
from wheelset_model.fmu import interface as spec  # noqa: E402
from wheelset_model.units import kmh_to_ms  # noqa: E402

V40 = kmh_to_ms(40)


def test_simulate_fmu_reports_instability(wheelset_fmu):
    for s0, stable in ((0.009, True), (0.014, False)):
        r = fmpy.simulate_fmu(str(wheelset_fmu), stop_time=0.05, step_size=1e-3,
                              start_values={"preset": "paper", "s0": s0},
                              output=["stable", "max_pole_real"])
        assert bool(r["stable"][-1]) is stable
    assert r["max_pole_real"][-1] == pytest.approx(53.599, rel=1e-3)  # the slip pole, 8.53 Hz


def test_fmu_equals_library_runtime(wheelset_fmu, tmp_path):
    """The FMU is a thin adapter: same numbers as the library's CoSimulation."""
    fmu = Fmu(wheelset_fmu, tmp_path, preset="paper", s0=0.012)
    vals = {**spec.defaults(), "preset": "paper", "s0": 0.012}
    sim = spec.build_simulation(vals)
    fmu.set("torque_excitation", 300.0)
    sim.set_inputs(torque_excitation=300.0)
    for _ in range(40):
        fmu.step(1e-3)
        sim.step(1e-3)
    got = fmu.get("wheel_twist", "slip_left", "adhesion_force_right")
    out = sim.outputs()
    ref = np.array([out["wheel_twist"], out["slip_left"], out["adhesion_force_right"]])
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=0)
    fmu.close()


BAD = [
    ("s0", 1.5, "s0 = 1.5: must be |s0| < 1"),
    ("s0", float("nan"), "s0 = nan: must be a finite number"),
    ("v", 0.0, "v = 0.0: must be >= 0.277778 m/s"),
    ("v", float("inf"), "v = inf: must be a finite number"),
    ("A", -0.2, "A = -0.2: must be >= 0"),
    ("A", 100.0, "A = 100.0: Re(E*/E)"),
    ("torque_excitation", float("nan"), "torque_excitation = nan"),
    ("preset", "fast", "preset = 'fast': must be one of"),
    ("modes", 0, "modes = 0: must be an integer in [1, 200]"),
    ("adhesion_scale", 0.0, "adhesion_scale = 0.0: must be in (0, 1.5]"),
    ("adhesion_scale", 1.6, "adhesion_scale = 1.6: must be in (0, 1.5]"),
    ("adhesion_scale", float("nan"), "adhesion_scale = nan: must be a finite number"),
]


@pytest.mark.parametrize("name,value,message", BAD, ids=[f"{b[0]}={b[1]}" for b in BAD])
def test_bad_start_values_give_fmi2error_with_message(wheelset_fmu, name, value, message):
    msgs = []

    def logger(env, inst, status, cat, msg):
        msgs.append((status, msg.decode()))

    with pytest.raises(FMICallException) as e:
        fmpy.simulate_fmu(str(wheelset_fmu), stop_time=0.01, step_size=1e-3,
                          start_values={name: value}, logger=logger, debug_logging=True)
    # refused by the setter itself: fmi2SetReal/Integer/String returns fmi2Error, logged
    assert e.value.status == 3 and "fmi2Set" in str(e.value), str(e.value)
    assert any(status == 3 and m.startswith("refused: ") and message in m for status, m in msgs)


def test_bad_input_during_run_and_bad_step(wheelset_fmu, tmp_path):
    fmu = Fmu(wheelset_fmu, tmp_path)
    fmu.step(1e-3, 3)
    before = fmu.get("slip_left")[0]
    with pytest.raises(FMICallException) as e:
        fmu.set("s0", -1.0)  # refused at once: the value is not taken
    assert e.value.status == 3 and "fmi2SetReal" in str(e.value)
    with pytest.raises(FMICallException) as e:  # a host that goes on is stopped at the step
        fmu.step(1e-3)
    assert e.value.status == 3
    assert fmu.get("slip_left")[0] == before  # nothing was advanced
    fmu.set("s0", 0.01)  # a valid value clears the refusal
    fmu.step(1e-3)
    for h in (-1e-3, 0.0, float("nan")):
        with pytest.raises(FMICallException) as e:
            fmu.f.doStep(currentCommunicationPoint=fmu.t, communicationStepSize=h)
        assert e.value.status == 3
    fmu.step(1e-3)  # still usable after refused calls
    fmu.close()


def test_slip_runaway_stops_with_error(wheelset_fmu, tmp_path):
    fmu = Fmu(wheelset_fmu, tmp_path, preset="paper", s0=0.014)
    fmu.set("torque_excitation", 1e4)
    with pytest.raises(FMICallException) as e:
        fmu.step(1e-3, 2000)  # the slip pole grows at 53.6 1/s
    assert e.value.status == 3
    assert np.all(np.isfinite(fmu.get("slip_left", "wheel_twist")))
    assert abs(fmu.get("slip_left")[0]) < 1
    fmu.close()


def test_state_roundtrip_exact(wheelset_fmu, tmp_path):
    fmu = Fmu(wheelset_fmu, tmp_path, preset="paper", s0=0.011)
    fmu.set("torque_excitation", 200.0)
    fmu.step(1e-3, 20)
    st = fmu.f.getFMUstate()
    blob = fmu.f.serializeFMUstate(st)
    fmu.step(1e-3, 30)
    y1 = fmu.get("wheel_twist", "slip_left", "slip_right")
    fmu.f.setFMUstate(st)
    fmu.step(1e-3, 30)
    y2 = fmu.get("wheel_twist", "slip_left", "slip_right")
    np.testing.assert_array_equal(y1, y2)
    st2 = fmu.f.deSerializeFMUstate(blob)
    fmu.f.setFMUstate(st2)
    fmu.step(1e-3, 30)
    np.testing.assert_array_equal(fmu.get("wheel_twist", "slip_left", "slip_right"), y1)
    # the serialised state holds the state vector exactly
    state = json.loads(bytes(blob).decode())
    assert len(state["runtime"]["x"]) > 10 and state["values"]["s0"] == 0.011
    fmu.f.freeFMUstate(st)
    fmu.f.freeFMUstate(st2)
    fmu.close()


def test_instances_are_independent(wheelset_fmu, tmp_path):
    a = Fmu(wheelset_fmu, tmp_path, "a", preset="paper", s0=0.009)
    b = Fmu(wheelset_fmu, tmp_path, "b", preset="paper", s0=0.013)
    a.set("torque_excitation", 100.0)
    b.set("torque_excitation", -50.0)
    for _ in range(25):  # interleaved
        a.step()
        b.step()
    ya, yb = a.get("wheel_twist")[0], b.get("wheel_twist")[0]
    a.close()
    b.close()
    solo = Fmu(wheelset_fmu, tmp_path, "c", preset="paper", s0=0.009)
    solo.set("torque_excitation", 100.0)
    solo.step(1e-3, 25)
    assert solo.get("wheel_twist")[0] == ya and ya != yb
    solo.close()


def test_reset(wheelset_fmu, tmp_path):
    fmu = Fmu(wheelset_fmu, tmp_path, preset="paper")
    fmu.set("torque_excitation", 100.0)
    fmu.step(1e-3, 10)
    y = fmu.get("wheel_twist")[0]
    fmu.f.reset()
    fmu.f.setupExperiment(startTime=0.0)
    fmu.f.enterInitializationMode()
    fmu.set("preset", "paper")
    fmu.f.exitInitializationMode()
    fmu.t = 0.0
    assert fmu.get("wheel_twist")[0] == 0.0
    fmu.set("torque_excitation", 100.0)
    fmu.step(1e-3, 10)
    assert fmu.get("wheel_twist")[0] == y
    fmu.close()


@pytest.mark.parametrize("runtime", ["python", "native"])
def test_slip_ramp_example_runs(request, runtime):
    fmu = (request.getfixturevalue("wheelset_fmu") if runtime == "python"
           else request.getfixturevalue("native_fmus")["paper"])
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
    try:
        import slip_ramp
    finally:
        sys.path.pop(0)
    res = slip_ramp.run(fmu, stop_time=1.0)
    assert bool(res["stable"][0]) and not bool(res["stable"][-1])
    t, tw = res["time"], np.abs(res["wheel_twist"])
    # the resonant twist response grows as the torsional damping falls
    assert tw[t > 0.9].max() > 5 * tw[(t > 0.1) & (t < 0.2)].max()


def test_fmu_uses_its_embedded_model_file(tmp_path):
    """A model file given to the build drives the FMU: wheel radius, disc mass; fmu-poles
    compares against that model, not the default one."""
    from wheelset_model import assemble
    from wheelset_model.fmu import build_fmu
    from wheelset_model.analysis.identification import compare_fmu_poles
    from wheelset_model.axle.modelfile import default_model, dump_model, load_model
    from wheelset_model.rail.poles import solve_poles
    from wheelset_model.rail.terms import OperatingPoint, rail_preset
    from dataclasses import replace

    m = default_model()
    m = replace(m, discs=tuple(replace(d, wheel_radius=0.46, mass=420.0) for d in m.discs))
    path = tmp_path / "axle.toml"
    path.write_text(dump_model(m))
    fmu_path = build_fmu(Path(__file__).resolve().parents[1] / "fmu_src" / "wheelset_rail.py",
                         tmp_path / "out", model_file=path)
    fmu = Fmu(fmu_path, tmp_path, preset="paper", s0=0.014)
    direct = solve_poles(assemble(load_model(path)), rail_preset("paper"),
                         OperatingPoint(0.014, V40))
    assert fmu.get("max_pole_real")[0] == pytest.approx(direct.max_real, rel=1e-6)
    fmu.close()
    c = compare_fmu_poles(fmu_path, {"s0": 0.009, "v": V40, "preset": "paper"})
    assert c.max_relative_error < 1e-6


def test_fmu_fast_and_exact_discretisation_agree(wheelset_fmu, tmp_path):
    """The FMU parameter ``discretisation``: with s0 and v changing at every step the two
    methods agree to 1e-6 of each output's peak (measured: 1e-10) and in ``stable``."""
    runs = {}
    for method in ("exact", "fast"):
        fmu = Fmu(wheelset_fmu, tmp_path, method, preset="paper", discretisation=method)
        fmu.set("torque_excitation", 100.0)
        rows = []
        for k in range(60):
            fmu.set("s0", 0.0116 + 5e-6 * k)  # through the adhesion peak at 0.011735
            fmu.set("v", V40 + 1e-4 * k)
            fmu.step(1e-3)
            rows.append(list(fmu.get("wheel_twist", "slip_left", "adhesion_force_left",
                                     "max_pole_real"))
                        + [fmu.f.getBoolean([fmu.vr["stable"]])[0]])
        runs[method] = np.array(rows, float)
        fmu.close()
    ex, fa = runs["exact"], runs["fast"]
    assert ex[:, 4].min() == 0 and ex[:, 4].max() == 1  # stable changes in the run
    np.testing.assert_array_equal(ex[:, 4], fa[:, 4])
    for i in range(3):
        assert np.abs(ex[:, i] - fa[:, i]).max() <= 1e-6 * np.abs(ex[:, i]).max()
    assert np.abs(ex[:, 3] - fa[:, 3]).max() <= 1e-6 * np.abs(ex[:, 3]).max() + 1e-9
