"""The self-contained (native) FMU: the same wheelset–rail model as the pythonfmu FMU, run by a
small C runtime that needs nothing but the C library.

* :mod:`.data` -- the model data out of :mod:`wheelset_model` (reduced matrices split into their
  operating-point pieces, contact-law constants), checked against the library's own model;
* :mod:`.export` -- generated C data, model description, compilation and packaging.

The C sources (``c/``: the FMI 2.0 API layer over one small core) are package data; the FMU
carries them in ``sources/`` so an importer can build the binary for its own platform.
"""

from wheelset_model.fmu.native.data import NativeModel, native_model

__all__ = ["NativeModel", "native_model", "build_native_fmu"]


def __getattr__(name):
    if name == "build_native_fmu":
        from wheelset_model.fmu.native.export import build_native_fmu

        return build_native_fmu
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
