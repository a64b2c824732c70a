"""The wheelset FMUs (Python and native) on libcosim (the Open Simulation Platform's C++
co-simulation engine): alone, and two instances coupled -- equal to fmpy's results, clean
process exits."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
pytest.importorskip("libcosimpy")

from wheelset_model.analysis.cosim import read_osp, run_fmpy, run_libcosim  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
H, STOP = 1e-3, 0.3
OUTPUTS = ["wheel_twist", "slip_left", "slip_right", "adhesion_force_left",
           "adhesion_force_right", "wheel_vertical_left", "wheel_longitudinal_right",
           "max_pole_real"]


def _osp(folder, simulators: dict, connections=()) -> str:
    sims = "".join(
        f'<Simulator name="{n}" source="{fmu.name}"><InitialValues>' + "".join(
            f'<InitialValue variable="{k}"><Real value="{v!r}"/></InitialValue>'
            for k, v in start.items()) + "</InitialValues></Simulator>"
        for n, (fmu, start) in simulators.items())
    conns = "".join(f'<VariableConnection><Variable simulator="{a}" name="{av}"/>'
                    f'<Variable simulator="{b}" name="{bv}"/></VariableConnection>'
                    for a, av, b, bv in connections)
    text = ('<?xml version="1.0" encoding="UTF-8"?>\n<OspSystemStructure xmlns='
            '"http://opensimulationplatform.com/MSMI/OSPSystemStructure" version="0.1">'
            f"<BaseStepSize>{H!r}</BaseStepSize><Algorithm>fixedStep</Algorithm><Simulators>{sims}</Simulators>"
            f"<Connections>{conns}</Connections></OspSystemStructure>\n")
    path = folder / "OspSystemStructure.xml"
    path.write_text(text)
    return path


@pytest.fixture(scope="module", params=["python", "native"])
def wheelset_fmu(request):
    """Each FMU in turn: the tests below run on both."""
    if request.param == "python":
        return request.getfixturevalue("wheelset_fmu")
    return request.getfixturevalue("native_fmus")["full"]


@pytest.fixture(scope="module")
def folder(wheelset_fmu, tmp_path_factory):
    import shutil

    d = tmp_path_factory.mktemp("libcosim")
    shutil.copy(wheelset_fmu, d / wheelset_fmu.name)
    return d


def _peak_error(a: dict, b: dict) -> dict:
    return {k: float(np.abs(a[k] - b[k]).max() / max(np.abs(b[k]).max(), 1e-300))
            for k in a if k not in ("time", "error")}


def test_alone_equals_fmpy(folder, wheelset_fmu):
    start = {"s0": 0.009, "v": 12.5, "torque_excitation": 1000.0, "vertical_force_right": 3e3}
    osp = _osp(folder, {"ws": (wheelset_fmu, start)})
    a = run_libcosim(osp, STOP, {"ws": OUTPUTS})
    assert a["error"] is None and len(a["time"]) == round(STOP / H)
    ref = fmpy.simulate_fmu(str(wheelset_fmu), start_values=start, stop_time=STOP, step_size=H,
                            output_interval=H)
    for name in OUTPUTS:
        peak = np.abs(ref[name][1:]).max()
        err = np.abs(a[f"ws.{name}"] - ref[name][1:]).max()
        assert err <= 1e-9 * max(peak, 1e-300), (name, err, peak)


def test_two_coupled_instances_equal_fmpy_and_start_from_the_first_s0(folder, wheelset_fmu):
    """ws1.slip_left -> ws2.s0: the second wheelset's operating slip follows the first's
    actual slip; in Initialization Mode that is ws1's s0 (outputs are real values there)."""
    osp = _osp(folder, {"ws1": (wheelset_fmu, {"s0": 0.008, "torque_excitation": 2000.0}),
                        "ws2": (wheelset_fmu, {"s0": 0.001, "vertical_force_left": 1e3})},
               connections=[("ws1", "slip_left", "ws2", "s0")])
    record = {"ws1": ["slip_left"], "ws2": ["s0", "slip_left", "adhesion_force_left",
                                            "wheel_vertical_left"]}
    a = run_libcosim(osp, STOP, record)
    b = run_fmpy(read_osp(osp), STOP, record)
    assert a["error"] is None and b["error"] is None
    worst = _peak_error(a, b)
    assert max(worst.values()) < 1e-9, worst
    assert a["ws2.s0"][0] == pytest.approx(0.008, abs=1e-15)  # the first step ran at ws1's s0
    assert np.array_equal(a["ws2.s0"][1:], a["ws1.slip_left"][:-1])  # one step later after


def test_five_fresh_processes_exit_cleanly(folder, wheelset_fmu):
    osp = _osp(folder, {"ws1": (wheelset_fmu, {"torque_excitation": 500.0}),
                        "ws2": (wheelset_fmu, {})}, [("ws1", "slip_left", "ws2", "s0")])
    script = textwrap.dedent(f"""
        from wheelset_model.analysis.cosim import run_libcosim
        r = run_libcosim({str(osp)!r}, 0.05, {{"ws2": ["slip_left"]}})
        assert r["error"] is None
        print("done", r["ws2.slip_left"][-1])
    """)
    for _ in range(5):
        r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                           timeout=300, cwd=ROOT)
        assert r.returncode == 0 and "done" in r.stdout, r.stderr[-2000:]
