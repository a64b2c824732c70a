"""Figure of a vehicle run (matplotlib imported lazily)."""

from __future__ import annotations

import numpy as np

from wheelset_model.plotting.base import _pyplot
from wheelset_model.units import ms_to_kmh


def plot_vehicle_run(run, path) -> None:
    """Speed, every axle's slip and adhesion force, and the motor torques of ``run``
    (:class:`~wheelset_model.vehicle.scenario.VehicleRun`) over time."""
    from wheelset_model.vehicle.scenario import DRIVES, WHEELSETS

    rec = run.record
    t = np.asarray(rec["time"])
    plt = _pyplot()
    fig, ax = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    ax[0].plot(t, ms_to_kmh(np.asarray(rec["body.v"])), color="k")
    ax[0].set_ylabel("speed [km/h]")
    for i, ws in enumerate(WHEELSETS):
        c = f"C{i}"
        ax[1].plot(t, rec[f"{ws}.slip_left"], color=c, label=ws)
        ax[2].plot(t, (np.asarray(rec[f"{ws}.adhesion_force_left"])
                       + np.asarray(rec[f"{ws}.adhesion_force_right"])) * 1e-3, color=c)
        wet = np.asarray(rec[f"{ws}.adhesion_scale"]) < 1.0
        if wet.any():
            ax[2].axvline(t[np.argmax(wet)], color=c, ls=":", lw=0.8)
    for j, d in enumerate(DRIVES):
        for k, ab in enumerate("ab"):
            ax[3].plot(t, np.asarray(rec[f"{d}.motor_torque_{ab}"]) * 1e-3,
                       color=f"C{2 * j + k}", label=f"{d} axle {ab}")
    ax[3].plot(t, np.asarray(rec["body.torque_demand"]) * 1e-3, "k--", lw=0.8, label="demand")
    ax[1].set_ylabel("slip (left wheel) [1]")
    ax[2].set_ylabel("adhesion force per axle [kN]\n(dotted: enters the patch)")
    ax[3].set_ylabel("motor torque [kN·m]")
    ax[3].set_xlabel("time [s]")
    ax[1].legend(fontsize=8)
    ax[3].legend(fontsize=8, ncol=3)
    state = "with anti-slip control" if run.controlled else "without control (gains 0)"
    fig.suptitle(f"Vehicle on the wet-rail patch, {state}"
                 + ("; stopped: slip run-away" if run.runaway and run.message else ""))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
