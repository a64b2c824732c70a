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


def test_overlapping_uses_share_the_limit(monkeypatch):
    """Two threads of one master whose set-up overlaps (A enters, B enters, A leaves, B
    leaves): the limit is set once, by A, and the host's setting restored once, after B has
    left — not when A leaves, under B's work.  (Observed on a recording controller: OpenBLAS
    reports its thread count unreliably to threads other than the one that set it, although
    the limit acts on all of them.)"""
    import threading

    from wheelset_model import _threads

    events = []

    class Limiter:
        def restore_original_limits(self):
            events.append("restore")

    class Controller:
        def limit(self, limits, user_api):
            events.append(("limit", limits, user_api))
            return Limiter()

    monkeypatch.setattr(_threads, "_CONTROLLER", [Controller()])
    a_in, b_in, a_out = threading.Event(), threading.Event(), threading.Event()

    def first():
        with one_blas_thread():
            a_in.set()
            b_in.wait(10)
        events.append("A left")
        a_out.set()

    def second():
        a_in.wait(10)
        with one_blas_thread():
            b_in.set()
            a_out.wait(10)
            events.append("B works")
        events.append("B left")

    workers = [threading.Thread(target=f) for f in (first, second)]
    for w in workers:
        w.start()
    for w in workers:
        w.join(20)
    assert events == [("limit", 1, "blas"), "A left", "B works", "restore", "B left"]
    with one_blas_thread():  # and a later use sets it again
        pass
    assert events[-2:] == [("limit", 1, "blas"), "restore"]
