"""Warming and locating the compiled kernels' on-disk cache (the FMU build ships it)."""

from __future__ import annotations

import glob
import os

import numpy as np

from wheelset_model.stepping import etd_kernels, kernels
from wheelset_model.stepping.etd_kernels import (adhesion_slope, advance_interpolated, advance_step,
                                                 state_forces, substep_count, wheel_forces)
from wheelset_model.stepping.kernels import (box_basis, dense_output, dense_step, form_on_support,
                                             low_rank_apply, low_rank_step)


def warm_up() -> None:
    """Compile (or load from the on-disk cache) every kernel for the argument types the
    library passes, on tiny arrays: the FMU build calls it so that the FMU ships compiled
    kernels (``wheelset_model.fmu.build``)."""
    m, q, p = 4, 4, 3
    law = np.array([0.01, 11.0, 1.0e5, 0.3, 0.005, 0.4, 0.1, 0.1, 1.0])
    Gt, O = np.zeros((m + 6 + p, m + q)), np.zeros((q, m))
    C0, U, V = np.zeros((2, m + p + 1)), np.zeros((2, 1)), np.zeros((1, m + p + 1))
    index, basis, geo = np.zeros(1, np.int64), np.zeros(9), np.zeros(6)
    x, u, out, yout = np.zeros(m), np.zeros(p), np.zeros(m + 3), np.zeros(2)
    dense_step(np.zeros((m, m)), np.zeros((m, p)), x, u, np.zeros(m))
    dense_output(np.zeros((2, m)), np.zeros((2, p)), np.zeros(2), x, u, yout)
    low_rank_step(np.zeros((m, 2)), np.zeros((2, m + p)), np.zeros((2, 1)),
                  np.zeros((1, m + p + 1)), np.zeros(3, np.int64), 2, basis, x, u,
                  np.zeros(m), yout)
    box_basis(geo, 3, 3, 1, 0.0, 0.0, 1.0, basis)  # numpy and Python floats: one signature
    form_on_support(np.zeros((1, 2)), np.zeros(2, np.int64), np.full(1, 2, np.int64),
                    np.zeros(1, np.int64), basis, np.zeros((1, 2)))
    low_rank_apply(C0, U, V, index, basis, np.zeros(m + p + 1), yout)
    wheel_forces(np.zeros(q), law, True, np.zeros(4))
    state_forces(O, x, law, True, np.zeros(4))
    substep_count(O, x, law, 1, 1.0)
    advance_step(Gt, O, x, u, 1, 1e-4, 0.0, law, True, out, 1, 0.0, C0, U, V, index, basis, yout)
    advance_interpolated(np.zeros((1, Gt.size)), np.arange(Gt.size, dtype=np.int64),
                         np.full(1, Gt.size, np.int64), np.zeros(1, np.int64), geo, 3, 3, 1,
                         np.zeros(9), Gt, O, x, u, 1, 1e-4, 0.0, law, True, out, 1, 0.0, C0, U,
                         V, index, geo, 3, 3, 1, basis, yout, 0.0, 0.0, 1.0, np.zeros((9, 1)))
    adhesion_slope(0.0, 0.005, 0.4, 0.1, 0.1)


def cache_files() -> list:
    """The on-disk cache files of the compiled kernels (empty when they run interpreted or
    the cache location cannot be told): what :func:`warm_up` leaves behind."""
    files = set()
    for module in (kernels, etd_kernels):
        stem = os.path.splitext(os.path.basename(module.__file__))[0]
        for obj in vars(module).values():
            path = getattr(getattr(obj, "_cache", None), "_cache_path", None)
            if path:  # numba keeps its cache directory there (not a public attribute)
                # the entries of this version of the function only (named by its first line)
                name = f"{stem}.{obj.py_func.__qualname__}-{obj.py_func.__code__.co_firstlineno}."
                files.update(glob.glob(os.path.join(path, glob.escape(name) + "*nb[ic]")))
    return sorted(files)
