"""The rail condition adhesion_scale on the Python paths: whole runs of the Python FMU's runtime
(``CoSimulation``, the object its slave steps) with the scale held, jumping (a wet patch),
falling at every step and creeping (with v at 1 m/s², and with the whole point drifting
slowly: v at 0.1 m/s²), ``fast`` side by side with ``exact`` in one process, every step timed
from the first (set-up the inputs trigger included), every output read.  Part of
``python benchmarks/run.py`` (``--only rail_condition``)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time

V40 = 40.0 / 3.6
STEPS = 1000
#: s0 and v moving a step: v at 1 m/s², or the whole point drifting slowly (v at 0.1 m/s²)
RAMP, SLOW = (5e-7, 1e-3), (1e-7, 1e-4)

#: adhesion_scale at step k and the drift of s0 and v
CASES = {
    "held": (lambda k: 1.0, RAMP),
    "wet patch (1 -> 0.4 at 0.2 s)": (lambda k: 1.0 if k < 200 else 0.4, RAMP),
    "falling (1 -> 0.5 over 0.3 s)": (
        lambda k: 1.0 - 0.5 * min(max(k - 100, 0), 300) / 300, RAMP),
    "creeping (-1e-5 a step)": (lambda k: 1.0 - 1e-5 * k, RAMP),
    "creeping, slow drift": (lambda k: 1.0 - 1e-5 * k, SLOW),
}


def _run(model, method, contact_model, case, steps):
    """Mean step [s] of a whole run, boxes and exact points of the outputs' discretiser."""
    from wheelset_model.fmu.runtime import CoSimulation

    scale, (ds, dv) = case
    t0 = time.perf_counter()
    sim = CoSimulation(model, 0.009, V40, contact_model=contact_model, discretisation=method)
    for k in range(steps):
        sim.set_inputs(s0=0.009 + ds * k, v=V40 + dv * k, adhesion_scale=scale(k),
                       torque_excitation=200.0 * math.sin(40.0 * k * 1e-3),
                       vertical_force_left=100.0)
        sim.step(1e-3)
        sim.outputs().complete()
    mean = (time.perf_counter() - t0) / steps
    d = sim.discretiser
    return mean, d.boxes_built, d.exact_points


def rail_condition(quick):
    from wheelset_model.axle.assembly import assemble
    from wheelset_model.axle.modelfile import default_model
    from wheelset_model.rail.linear_model import LinearWheelsetModel
    from wheelset_model.rail.terms import rail_preset

    steps = 200 if quick else STEPS
    mats = assemble(default_model())
    cases = [("nonlinear", p) for p in ("paper", "full")] + [("linear", "paper")]
    for contact_model, preset in cases:
        model = LinearWheelsetModel(mats, rail_preset(preset), modes=16)
        print(f"{contact_model} contact, {preset} preset, {steps} steps of 1 ms "
              "(mean step over the whole run; boxes / exact points of the outputs' map)")
        for name, case in CASES.items():
            if contact_model == "linear" and not name.startswith("creeping"):
                continue  # linear contact's Python boxes: the cases that could box over c
            fast = _run(model, "fast", contact_model, case, steps)
            exact = _run(model, "exact", contact_model, case, steps)
            print(f"  {name:<32} fast {fast[0] * 1e3:8.3f} ms ({fast[1]:3d} / {fast[2]:3d})"
                  f"   exact {exact[0] * 1e3:8.3f} ms   ratio {fast[0] / exact[0]:6.3f}")
    _default_threads(steps)


#: the full preset's held and falling runs in a process with OpenBLAS's default threads
THREADS_SCRIPT = """
import sys
sys.path.insert(0, sys.argv[1])
from rail_condition import CASES, _run
from wheelset_model.axle.assembly import assemble
from wheelset_model.axle.modelfile import default_model
from wheelset_model.rail.linear_model import LinearWheelsetModel
from wheelset_model.rail.terms import rail_preset
model = LinearWheelsetModel(assemble(default_model()), rail_preset("full"), modes=16)
for name in ("held", "falling (1 -> 0.5 over 0.3 s)"):
    print(name, *(f"{_run(model, m, 'nonlinear', CASES[name], int(sys.argv[2]))[0]:.6e}"
                  for m in ("fast", "exact")))
"""


def _default_threads(steps):
    """The set-up a step triggers runs on one BLAS thread in any host: the full preset's runs
    in a process with OpenBLAS's default threads, beside the same runs pinned to one."""
    print("nonlinear contact, full preset, OpenBLAS's default threads against one thread "
          "(mean step of the whole run, fast / exact)")
    here = os.path.dirname(os.path.abspath(__file__))
    for label, threads in (("default threads", None), ("one thread", "1")):
        env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
        if threads:
            env["OPENBLAS_NUM_THREADS"] = threads
        out = subprocess.run([sys.executable, "-c", THREADS_SCRIPT, here, str(steps // 2)],
                             env=env, capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            name, fast, exact = line.rsplit(" ", 2)
            print(f"  {label:<16} {name:<32} fast {float(fast) * 1e3:8.3f} ms"
                  f"   exact {float(exact) * 1e3:8.3f} ms")

