"""The system-level co-simulation example: wheelset FMU + traction-drive FMU (anti-slip
controller) under a fixed-step fmpy master; closed-loop poles against python-control."""

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fmpy")
pytest.importorskip("control")

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
import cosim_traction as ct  # noqa: E402

sys.path.pop(0)


@pytest.fixture(scope="module")
def drive_fmu(tmp_path_factory):
    from wheelset_model.fmu_build import build_fmu

    src = Path(ct.__file__).resolve().parent / "traction_drive" / "traction_drive.py"
    return build_fmu(src, tmp_path_factory.mktemp("drive"), project_files=[])


def test_open_loop_runs_away_controller_keeps_it_stable(wheelset_fmu, drive_fmu, tmp_path):
    open_ = ct.run(wheelset_fmu, drive_fmu, stop_time=0.4, controller=False,
                   work_dir=tmp_path / "o")
    assert open_["error"] is not None and 0.15 < open_["error"]["time"] < 0.3
    assert "status 3" in open_["error"]["message"]  # fmi2Error
    assert np.all(np.isfinite(open_["slip_left"]))
    closed = ct.run(wheelset_fmu, drive_fmu, stop_time=0.4, controller=True,
                    work_dir=tmp_path / "c")
    assert closed["error"] is None
    dev = np.abs(closed["slip_left"] - ct.S0)
    assert dev[-500:].max() < 0.1 * dev.max()  # decays (nonlinear contact; slowest mode
    # of the loop: torsion, -6.1 1/s)
    assert np.abs(closed["torque"]).max() < 1e4


def test_predicted_poles_match_cosimulation(wheelset_fmu, drive_fmu, tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unused wheelset inputs/outputs in interconnect
        ol, _ = ct.predicted_poles(controller=False)
        cl_poles, cl = ct.predicted_poles(controller=True)
    assert ol.real.max() == pytest.approx(2 * np.pi * 7.27, rel=2e-3)  # slip pole with drive
    nonzero = cl_poles[np.abs(cl_poles) > 1e-6]
    assert nonzero.real.max() < -5.0  # every mode damped; λ = 0 is the free rotation angle
    step = 1e-4
    res = ct.run(wheelset_fmu, drive_fmu, stop_time=0.16, step=step, controller=True,
                 contact_model="linear", work_dir=tmp_path / "l")
    rows = ct.compare(res, step, cl)
    freqs = sorted(abs(p.imag) / (2 * np.pi) for p, _, _ in rows)
    assert len(rows) == 4 and freqs[-1] == pytest.approx(81.25, abs=0.1)  # torsion
    for pred, ident, err in rows:
        assert err < 0.01, (pred, ident, err)
