"""The anti-slip design's time in units of the machine's bare ``eigh`` (the issue's measure),
measured as ``wheelset design-antislip`` measures it: the reference eigh just before, then the
whole design from the model build to the final check.  Part of ``python benchmarks/run.py``
(``--only design_antislip``)."""

from __future__ import annotations

import os
import time


def _design(workers: int, grid: int):
    from wheelset_model.analysis.antislip_design import (default_grid, design_antislip,
                                                         fmu_linear_model)
    from wheelset_model.axle.modal import reference_eigh_seconds

    eigh = reference_eigh_seconds()
    start = time.perf_counter()
    model = fmu_linear_model()
    design = design_antislip(model, *default_grid(n_slip=grid, n_speed=grid), workers=workers)
    return time.perf_counter() - start, eigh, design


def design_antislip(quick: bool) -> None:
    grid = 6 if quick else 12
    cores = os.cpu_count() or 1
    runs = [cores] if quick or cores == 1 else [cores, 1]
    print(f"anti-slip design on the default {grid} × {grid} grid, timed from the model build, "
          "the reference eigh measured just before each run")
    for workers in runs:
        seconds, eigh, d = _design(workers, grid)
        print(f"  --workers {workers}: {seconds:6.1f} s = {seconds / eigh:7.0f} eigh "
              f"(eigh {eigh * 1e3:.2f} ms); requirements met: {d.meets_requirements}, "
              f"zeta {d.worst.worst_damping:.4f}, {d.gain_margin_db:.2f} dB, "
              f"{d.phase_margin_deg:.1f} deg")
