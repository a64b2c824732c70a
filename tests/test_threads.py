"""BLAS threads of the set-up work a step triggers: in a host's process the thread count is
the host's (OpenBLAS takes one per core), and the small matrices of a box or an exact
discretisation then cost several times more (docs/performance.md, "Threads")."""

import numpy as np
import pytest
from threadpoolctl import threadpool_info, threadpool_limits

from wheelset_model._threads import one_blas_thread
from wheelset_model.fmu.runtime import CoSimulation
from wheelset_model.rail import linear_model
from wheelset_model.rail.linear_model import LinearWheelsetModel
from wheelset_model.rail.terms import rail_preset
from wheelset_model.stepping import discretisation, etd_maps, step_maps


def _blas_threads() -> set:
    return {lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}


def test_one_blas_thread_limits_and_restores():
    with threadpool_limits(limits=2, user_api="blas"):
        assert _blas_threads() == {2}
        with one_blas_thread():
            assert _blas_threads() == {1}
        assert _blas_threads() == {2}


@pytest.mark.parametrize("contact_model", ["linear", "nonlinear"])
def test_set_up_of_a_step_runs_on_one_thread(default_matrices, monkeypatch, contact_model):
    """A run in a process with two BLAS threads: every exact discretisation, box node,
    substep map and eigen-solution its steps make sees one thread."""
    seen = []

    def spy(f):
        def wrapped(*args, **kwargs):
            seen.append((f.__name__, _blas_threads()))
            return f(*args, **kwargs)
        return wrapped

    monkeypatch.setattr(discretisation, "discretise", spy(discretisation.discretise))
    monkeypatch.setattr(step_maps, "discretise", spy(step_maps.discretise))
    monkeypatch.setattr(etd_maps, "phi_functions", spy(etd_maps.phi_functions))
    monkeypatch.setattr(linear_model.sla, "eigvals", spy(linear_model.sla.eigvals))
    model = LinearWheelsetModel(default_matrices, rail_preset("paper"), modes=16)
    with threadpool_limits(limits=2, user_api="blas"):
        sim = CoSimulation(model, 0.009, 11.1, contact_model=contact_model)
        for k in range(4):  # an exact first point, then a box, then steps inside it
            sim.set_inputs(s0=0.009 + 1e-6 * k, v=11.1 + 1e-4 * k,
                           adhesion_scale=1.0 - 0.1 * (k == 3))  # and a jump: exact
            sim.step(1e-3)
            sim.outputs().complete()
        assert _blas_threads() == {2}  # the host's setting is left as it was
    names = {name for name, _ in seen}
    assert {"discretise", "eigvals"} <= names
    assert ("phi_functions" in names) is (contact_model == "nonlinear")
    assert all(threads == {1} for _, threads in seen), seen
    assert np.isfinite(sim.state.x).all()
