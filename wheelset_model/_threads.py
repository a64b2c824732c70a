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
