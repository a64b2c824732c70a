"""Slip ramp 0.009 -> 0.014 at 40 km/h through the FMU, driven by fmpy.simulate_fmu.

The wheelset starts on the rising branch of the adhesion curve (stable); an 80 Hz drive-torque
ripple of 100 N·m keeps the torsional mode excited while the slip is ramped past the adhesion
peak (s0 ≈ 0.0117 at 40 km/h). As the torsional damping falls the twist response grows.
Two instabilities appear, both from the linear model's poles (``max_pole_real``):

* at the peak, dμ/ds < 0 makes the free rotation's real pole positive: the wheelset spins
  up, the slip runs away (``slip_left`` grows exponentially) — the FMU's ``stable`` turns
  false here;
* beyond the critical slip (≈ 0.0138, paper preset) the 80 Hz torsional mode turns unstable
  too and the wheel twist oscillation grows (slowly: +0.28 Hz at s0 = 0.014).

The plot shows |slip − s0| and |twist| on a log scale, where exponential growth is a
straight line.

usage: python examples/slip_ramp.py [--fmu PATH] [--runtime python|native] [--out DIR]
                                    [--stop-time T] [--preset paper|full]

Without ``--fmu`` the FMU is built into a temporary folder first: WheelsetRail.fmu, or with
``--runtime native`` WheelsetRailNative.fmu (whose preset is fixed when it is built).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def run(fmu: str | Path, stop_time: float = 1.5, step: float = 1e-3, preset: str = "paper"):
    """Simulate the ramp; returns fmpy's structured result array."""
    import fmpy

    from wheelset_model.units import kmh_to_ms

    t_ramp0, t_ramp1 = 0.2 * stop_time, 0.8 * stop_time
    inputs = np.zeros(int(round(stop_time / step)) + 1,
                      dtype=[("time", float), ("s0", float), ("torque_excitation", float)])
    inputs["time"] = np.linspace(0.0, stop_time, len(inputs))
    inputs["s0"] = np.interp(inputs["time"], [0.0, t_ramp0, t_ramp1, stop_time],
                             [0.009, 0.009, 0.014, 0.014])
    # a steady 80 Hz drive-torque ripple (100 N·m) keeps the torsional mode excited
    inputs["torque_excitation"] = 100.0 * np.sin(2 * np.pi * 80.0 * inputs["time"])
    from wheelset_model.fmu.native.description import split_constants

    # a native FMU has its preset built in: checked, not set
    start, _ = split_constants(fmu, {"preset": preset, "v": kmh_to_ms(40.0)})
    return fmpy.simulate_fmu(
        str(fmu), start_time=0.0, stop_time=stop_time, step_size=step, output_interval=step,
        start_values=start, input=inputs,
        output=["s0", "slip_left", "wheel_twist", "adhesion_force_left", "stable",
                "max_pole_real"])


def growth_rate(t, y, t_from: float, t_to: float, period: float = 1 / 80) -> float:
    """Least-squares growth rate [1/s] of the envelope of |y| between two times [s]: the
    maxima over windows of ``period`` seconds, fitted in log scale."""
    t, y = np.asarray(t), np.abs(np.asarray(y))
    win = max(int(round(period / (t[1] - t[0]))), 1)
    idx = np.nonzero((t >= t_from) & (t <= t_to))[0]
    tt, env = [], []
    for k in range(idx[0], idx[-1] - win, win):
        j = k + int(np.argmax(y[k:k + win]))
        tt.append(t[j])
        env.append(y[j])
    return float(np.polyfit(tt, np.log(np.maximum(env, 1e-300)), 1)[0])


def plot(result, path):
    from wheelset_model.plotting.base import _pyplot

    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    t = result["time"]
    axes[0].plot(t, result["s0"])
    axes[0].set_ylabel("slip s0 [-]")
    axes[1].semilogy(t, np.abs(result["slip_left"] - result["s0"]) + 1e-30)
    axes[1].set_ylabel("|slip − s0| [-]")
    axes[2].semilogy(t, np.abs(result["wheel_twist"]) + 1e-30)
    axes[2].set_ylabel("|wheel twist| [rad]")
    axes[3].plot(t, result["max_pole_real"] / (2 * np.pi))
    axes[3].axhline(0, color="k", lw=0.8)
    axes[3].set_ylabel("max Re λ/2π [Hz]")
    axes[3].set_xlabel("time [s]")
    axes[0].set_title("Slip ramp at 40 km/h through the adhesion peak (FMU, fmpy)")
    for a in axes:
        a.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    return fig


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fmu", help="WheelsetRail.fmu or WheelsetRailNative.fmu (default: build one)")
    ap.add_argument("--runtime", choices=("python", "native"), default="python",
                    help="the FMU to build when --fmu is not given")
    ap.add_argument("--out", default=".", help="output folder for the PNG and CSV")
    ap.add_argument("--stop-time", type=float, default=1.5)
    ap.add_argument("--preset", choices=("paper", "full"), default="paper")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        fmu = a.fmu
        if fmu is None:
            sys.path.insert(0, str(ROOT))
            from wheelset_model.fmu import build_fmu
            from wheelset_model.fmu.native import build_native_fmu

            fmu = (build_native_fmu(tmp, preset=a.preset) if a.runtime == "native"
                   else build_fmu(ROOT / "fmu_src" / "wheelset_rail.py", tmp))
        res = run(fmu, a.stop_time, preset=a.preset)
    plot(res, out / "slip_ramp.png")
    np.savetxt(out / "slip_ramp.csv", np.column_stack([res[n] for n in res.dtype.names]),
               delimiter=",", header=",".join(res.dtype.names), comments="")
    unstable = res["time"][~res["stable"].astype(bool)]
    print(f"stable -> unstable at t = {unstable[0]:.3f} s (s0 = "
          f"{np.interp(unstable[0], res['time'], res['s0']):.5f})" if len(unstable) else "stayed stable")
    t = res["time"]
    amp = lambda t0, t1: np.abs(res["wheel_twist"][(t >= t0) & (t <= t1)]).max()
    print(f"twist amplitude: {amp(0.1 * a.stop_time, 0.2 * a.stop_time):.3g} rad at s0 = 0.009, "
          f"{amp(0.9 * a.stop_time, a.stop_time):.3g} rad at s0 = 0.014")
    print(f"slip growth rate at the end: {growth_rate(t, res['slip_left'] - res['s0'], 0.8 * a.stop_time, a.stop_time):.2f} 1/s")
    print(f"wrote {out / 'slip_ramp.png'} and {out / 'slip_ramp.csv'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
