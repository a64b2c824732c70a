"""The design's grid points scored and checked in local processes.

The search (:func:`~.antislip_design.tune`) asks for the worst score of one candidate
controller over 14–22 points thousands of times; each score is about half a millisecond.
A :class:`ScorePool` keeps the points in ``workers`` processes started once (the points are
sent once, or inherited where processes fork) and splits each request's points between them,
so that every core works on every evaluation, whatever the number of speed bands.  Each
point's score is computed by the same code whichever process runs it, so the results do not
depend on the number of workers.
"""

from __future__ import annotations

import multiprocessing

from wheelset_model.analysis.antislip import Candidate
from wheelset_model.errors import WheelsetError


def _scores(points, indices, controller, req):
    if not indices:
        return []
    cand = Candidate(controller, points[indices[0]].plant.radius)
    return [points[i].score(cand, req) for i in indices]


def _checks(points, jobs):
    return [points[i].check(c) for i, c in jobs]


_TASKS = {"scores": _scores, "checks": _checks}


def _serve(conn, points):
    """A worker: answer ``(task, *args)`` requests on ``conn`` until ``None``."""
    while True:
        msg = conn.recv()
        if msg is None:
            break
        try:
            conn.send((True, _TASKS[msg[0]](points, *msg[1:])))
        except Exception as exc:  # handed to the caller, raised there
            conn.send((False, exc))
    conn.close()


class ScorePool:
    """``points`` (:class:`~.antislip.LoopPoint`) scored and checked by index in ``workers``
    local processes (1: in this process).  Use as a context manager."""

    def __init__(self, points, workers: int = 1):
        if not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
            raise WheelsetError([f"workers = {workers!r}: must be an integer >= 1"], "executor")
        self.points = list(points)
        self.workers = int(workers)
        self._conns, self._procs = [], []

    def __enter__(self):
        if self.workers > 1:
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
            for _ in range(self.workers):
                mine, theirs = ctx.Pipe()
                proc = ctx.Process(target=_serve, args=(theirs, self.points), daemon=True)
                proc.start()
                theirs.close()
                self._conns.append(mine)
                self._procs.append(proc)
        return self

    def __exit__(self, *exc):
        for conn in self._conns:
            try:
                conn.send(None)
            except OSError:
                pass
        for proc in self._procs:
            proc.join(timeout=10)
            if proc.is_alive():
                proc.terminate()
        self._conns, self._procs = [], []

    def _run(self, task: str, items: list, *args) -> list:
        """``task`` over ``items`` split round-robin between the workers, in order."""
        if not self._conns:
            return _TASKS[task](self.points, items, *args)
        n = len(self._conns)
        for k, conn in enumerate(self._conns):
            conn.send((task, items[k::n], *args))
        out, failed = [None] * len(items), None
        for k, conn in enumerate(self._conns):  # every reply read, so the pipes stay in step
            ok, value = conn.recv()
            if ok:
                out[k::n] = value
            elif failed is None:
                failed = value
        if failed is not None:
            raise failed
        return out

    def scores(self, controller, req, indices) -> list[float]:
        """:meth:`~.antislip.LoopPoint.score` of ``controller`` at the points ``indices``."""
        return self._run("scores", list(indices), controller, req)

    def checks(self, jobs) -> list:
        """:meth:`~.antislip.LoopPoint.check` for each ``(index, controller or None)``."""
        return self._run("checks", list(jobs))
