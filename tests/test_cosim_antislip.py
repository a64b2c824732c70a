"""The designed anti-slip controller as an FMU, co-simulated with WheelsetRail.fmu (nonlinear
contact): no slip run-away, the torsion decays, the poles match python-control's."""

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("fmpy")
pytest.importorskip("control")
pytest.importorskip("libcosimpy")

from wheelset_model.analysis.antislip_design import design_antislip, fmu_linear_model  # noqa: E402
from wheelset_model.analysis.cosim_check import (CosimSetup, FmpyRunner,  # noqa: E402
                                                 LibcosimRunner, loop_setup,
                                                 verify_cosimulation)
from wheelset_model.analysis.drive_loop import DriveParameters  # noqa: E402
from wheelset_model.units import kmh_to_ms  # noqa: E402

SLAVE = Path(__file__).resolve().parents[1] / "examples" / "antislip_drive" / "antislip_drive.py"


@pytest.fixture(scope="module")
def drive_fmu(tmp_path_factory):
    from wheelset_model.fmu import build_fmu

    return build_fmu(SLAVE, tmp_path_factory.mktemp("antislip"), project_files=[])


@pytest.fixture(scope="module")
def design():
    """A design on a grid through both co-simulated points (s0 = 0.014, 40 km/h and the
    corner s0 = 0.03, 10 km/h, the full grid's worst point)."""
    model = fmu_linear_model(preset="full")
    d = design_antislip(model, np.array([0.006, 0.014, 0.03]), kmh_to_ms(np.array([10.0, 40.0])))
    assert d.meets_requirements, d.table()
    return model, d


class CountingRunner:
    """A master that delegates to libcosim and counts its runs: the runner is pluggable."""

    name = "counting-libcosim"
    late_feedthrough = True  # libcosim's exchange: the discrete model applies

    def __init__(self):
        self.runs = 0

    def __call__(self, setup: CosimSetup):
        assert isinstance(setup, CosimSetup)
        self.runs += 1
        return LibcosimRunner()(setup)


@pytest.mark.parametrize("s0, kmh", [(0.014, 40.0), (0.03, 10.0)])
def test_cosimulation_verifies_the_design(wheelset_fmu, drive_fmu, design, s0, kmh):
    model, d = design
    v = kmh_to_ms(kmh)
    ctrl = d.controller_at(s0, v)
    assert ctrl is not None  # both points are beyond the adhesion peak
    runner = CountingRunner()
    res = verify_cosimulation(wheelset_fmu, drive_fmu, model, s0, v, ctrl, runner=runner)
    assert runner.runs == 5  # 2 s run, three identification runs (±, linear), open loop
    assert res.runaway is None  # 2 s, nonlinear contact, no fmi2Error (|s| < 1)
    assert res.peak_slip_deviation > 1e-3  # the pulse was felt ...
    assert res.final_slip_deviation < 1e-3 * res.peak_slip_deviation  # ... and died out
    assert res.twist_decay < 0.01
    assert res.open_loop_runaway is not None  # without the controller the slip runs away
    freqs = np.abs(res.predicted.imag) / (2 * np.pi)
    assert np.any((freqs > 70) & (freqs < 90))  # the axle torsion is among the compared
    assert res.oscillatory.sum() >= 4 and (~res.oscillatory).sum() >= 1  # real poles too
    # every compared pole (complex and real) within 1 % on both contact models
    assert np.all(res.relative_errors < 0.01), res.to_dict()
    assert np.all(res.relative_errors_linear < 0.01), res.to_dict()
    assert res.passed()
    # the identification returns the co-simulation's own discrete poles: the oscillating ones
    # to 1e-3 (measured <= 6e-6) ... the real ones, which ERA separates less well in the
    # 80 ms window, only to the 1 % agreement with the prediction above: the real pole of the
    # lead and filters came out 2.7e-4 / 3.5e-3 (nonlinear / linear contact) off the discrete
    # pole with the 2 N·m identification pulse, 1.4e-2 with 0.2 N·m (docs/control.md)
    osc = res.oscillatory
    assert res.identification_errors()[osc].max() < 1e-3
    assert res.identification_errors(linear=True)[osc].max() < 1e-3
    # ... and what is left of the oscillating poles' difference is the explicit coupling's
    # shift, which halves with the step (the real pole's adds the identification error above)
    assert np.allclose(res.relative_errors[osc], res.coupling_errors[osc], rtol=0.1, atol=1e-4)
    assert len(res.to_dict()["poles"]) == len(res.predicted)


def test_drive_fmu_refuses_bad_parameters(wheelset_fmu, drive_fmu):
    setup = loop_setup(wheelset_fmu, drive_fmu, 0.014, kmh_to_ms(40), None, DriveParameters(),
                       0.5, stop_time=0.01)
    setup.start_values["drive"]["tau_sensor"] = 0.0
    rec = FmpyRunner()(setup)  # the drive logs the refusal and fails with fmi2Error
    assert rec.error is not None and "status 3" in rec.error["message"]
    assert rec.error["message"].startswith("drive")
