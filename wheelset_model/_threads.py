"""BLAS thread control.

Our matrices are small (a few hundred rows): a multi-threaded BLAS only adds
synchronisation cost, and on a loaded machine it made one eigen-solve 40x slower.
Heavy entry points (CLI, sweeps, FMU) run inside :func:`blas_threads`.
"""

from __future__ import annotations

import contextlib
import threading


def blas_threads(limit: int = 1):
    """Context manager limiting BLAS/LAPACK threads to ``limit`` (threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - declared dependency, keep working without it
        return contextlib.nullcontext()
    return threadpool_limits(limits=limit, user_api="blas")


_CONTROLLER = []  # the ThreadpoolController of one_blas_thread, made once (or None)
_LOCK = threading.Lock()
_HELD = [0, None]  # uses of one_blas_thread in progress, and the limiter of the outermost


def _controller():
    if not _CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # pragma: no cover - declared dependency, keep working without it
            _CONTROLLER.append(None)
        else:
            _CONTROLLER.append(ThreadpoolController())
    return _CONTROLLER[0]


@contextlib.contextmanager
def one_blas_thread():
    """Context manager running BLAS/LAPACK on one thread, for the set-up work of a time step
    (interpolation boxes, exact discretisations, eigen-solutions) that runs in a host's process
    whose thread setting we do not control.  It reuses one ``threadpoolctl`` controller made
    at the first call (about 20 µs per use instead of 2 ms for :func:`blas_threads`, which
    looks the libraries up each time); the BLAS libraries are those loaded by then (NumPy's
    and SciPy's: this is called only after both are imported).  The limit is process-wide, so
    uses that overlap (several FMU instances stepped from threads of one master) share it: the
    first to enter sets it, the last to leave restores the host's setting."""
    controller = _controller()
    if controller is None:  # pragma: no cover
        yield
        return
    with _LOCK:
        if _HELD[0] == 0:
            _HELD[1] = controller.limit(limits=1, user_api="blas")
        _HELD[0] += 1
    try:
        yield
    finally:
        with _LOCK:
            _HELD[0] -= 1
            if _HELD[0] == 0:
                _HELD[1].restore_original_limits()
                _HELD[1] = None
