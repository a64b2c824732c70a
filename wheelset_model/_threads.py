"""BLAS thread control.

Our matrices are small (a few hundred rows): a multi-threaded BLAS only adds
synchronisation cost, and on a loaded machine it made one eigen-solve 40x slower.
Heavy entry points (CLI, sweeps, FMU) run inside :func:`blas_threads`.
"""

from __future__ import annotations

import contextlib


def blas_threads(limit: int = 1):
    """Context manager limiting BLAS/LAPACK threads to ``limit`` (threadpoolctl)."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover - declared dependency, keep working without it
        return contextlib.nullcontext()
    return threadpool_limits(limits=limit, user_api="blas")


_CONTROLLER = []  # the ThreadpoolController of one_blas_thread, made once (or None)


def one_blas_thread():
    """Context manager running BLAS/LAPACK on one thread, for the set-up work of a time step
    (interpolation boxes, exact discretisations, eigen-solutions) that runs in a host's process
    whose thread setting we do not control.  It reuses one ``threadpoolctl`` controller made
    at the first call (about 20 µs per use instead of 2 ms for :func:`blas_threads`, which
    looks the libraries up each time); the BLAS libraries are those loaded by then (NumPy's
    and SciPy's: this is called only after both are imported)."""
    if not _CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # pragma: no cover - declared dependency, keep working without it
            _CONTROLLER.append(None)
        else:
            _CONTROLLER.append(ThreadpoolController())
    controller = _CONTROLLER[0]
    if controller is None:  # pragma: no cover
        return contextlib.nullcontext()
    return controller.limit(limits=1, user_api="blas")

