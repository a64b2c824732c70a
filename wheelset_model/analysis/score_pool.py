"""The design's grid points scored and checked in local processes.

The search (:func:`~.antislip_design.tune`) asks for the worst score of one candidate
controller over 7–15 points thousands of times; each score is about half a millisecond.
A :class:`ScorePool` keeps the points in ``workers`` processes started once (the points are
sent once, or inherited where processes fork) and splits each request's points between them,
so that every core works on every evaluation, whatever the number of speed bands.  Each
point's score is computed by the same code whichever process runs it, so the results do not
depend on the number of workers.  :func:`build_points` builds the points themselves in the
same way (each by the same code whatever process builds it).
"""

from __future__ import annotations

import multiprocessing

from wheelset_model.analysis.antislip import Candidate
from wheelset_model.errors import WheelsetError


#: What the processes of :func:`build_points` build from (inherited where processes fork).
_BUILD: tuple = ()


def _build_share(share):
    build, jobs = _BUILD
    return [build(*jobs[i]) for i in share]


def build_points(build, jobs, workers: int = 1) -> list:
    """``[build(*job) for job in jobs]``, shared out to ``workers`` local processes started
    by fork (where the platform has it; else here, serially), in order.  ``build`` and
    ``jobs`` are inherited by the processes, the results sent back."""
    global _BUILD
    jobs = list(jobs)
    n = min(int(workers), len(jobs))
    if n <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        return [build(*job) for job in jobs]
    _BUILD = (build, jobs)
    shares = [list(range(k, len(jobs), n)) for k in range(n)]
    try:
        with multiprocessing.get_context("fork").Pool(n) as pool:
            built = pool.map(_build_share, shares)
    finally:
        _BUILD = ()
    out = [None] * len(jobs)
    for share, values in zip(shares, built):
        for i, x in zip(share, values):
            out[i] = x
    return out


def _scores(points, indices, controller, req):
    if not indices:
        return []
    mine = [points[i] for i in indices]
    cand = Candidate(controller, mine[0].radius, mine)
    return [p.score(cand, req) for p in mine]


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
    local processes: this one and ``workers − 1`` started here (1: this one alone).  Each
    request's points are shared out by their cost (the reduced closed loop's size cubed, the
    largest first to the least loaded process).  Use as a context manager."""

    def __init__(self, points, workers: int = 1):
        if not (isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1):
            raise WheelsetError([f"workers = {workers!r}: must be an integer >= 1"], "executor")
        self.points = list(points)
        self.workers = int(workers)
        self._cost = [float(p.reduced.A.shape[0] + 9) ** 3 for p in self.points]
        self._conns, self._procs = [], []

    def __enter__(self):
        if self.workers > 1:
            methods = multiprocessing.get_all_start_methods()
            ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
            for _ in range(self.workers - 1):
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

    def _shares(self, indices: list[int]) -> list[list[int]]:
        """Positions in ``indices`` per process, balanced by cost (deterministic)."""
        n = len(self._conns) + 1
        load, shares = [0.0] * n, [[] for _ in range(n)]
        for pos in sorted(range(len(indices)), key=lambda q: -self._cost[indices[q]]):
            k = load.index(min(load))
            shares[k].append(pos)
            load[k] += self._cost[indices[pos]]
        return shares

    def _run(self, task: str, items: list, indices: list[int], *args) -> list:
        """``task`` over ``items`` (at the points ``indices``), shared out, results in order."""
        if not self._conns:
            return _TASKS[task](self.points, items, *args)
        shares = self._shares(indices)
        for conn, share in zip(self._conns, shares[1:]):
            conn.send((task, [items[q] for q in share], *args))
        replies, failed = [], None
        try:
            replies.append(_TASKS[task](self.points, [items[q] for q in shares[0]], *args))
        except Exception as exc:
            failed = exc
        for conn in self._conns:  # every reply read, so the pipes stay in step
            ok, value = conn.recv()
            replies.append(value if ok else None)
            if not ok and failed is None:
                failed = value
        if failed is not None:
            raise failed
        out = [None] * len(items)
        for share, values in zip(shares, replies):
            for q, x in zip(share, values):
                out[q] = x
        return out

    def scores(self, controller, req, indices) -> list[float]:
        """:meth:`~.antislip.LoopPoint.score` of ``controller`` at the points ``indices``."""
        indices = list(indices)
        return self._run("scores", indices, indices, controller, req)

    def checks(self, jobs) -> list:
        """:meth:`~.antislip.LoopPoint.check` for each ``(index, controller or None)``."""
        jobs = list(jobs)
        return self._run("checks", jobs, [i for i, _ in jobs])
