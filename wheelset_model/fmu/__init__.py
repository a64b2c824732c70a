"""The FMI 2.0 co-simulation FMU.

* :mod:`.interface` -- variables, units, checks, output dependencies, state (what the slave in
  ``fmu_src/`` needs; light: the FMU imports it at run time);
* :mod:`.runtime` -- time stepping of the linearised model for the slave and scripts;
* :mod:`.build` -- the build: pythonfmu, :mod:`.model_description`, :mod:`.binary` (patches of
  pythonfmu's wrapper), :mod:`.loader` (the FMU's own binary for compiled hosts).

The build's names are importable from here (``from wheelset_model.fmu import build_fmu``); they
load on first use, so that the FMU's runtime never imports the build's dependencies.
"""

from importlib import import_module

_EXPORTS = {
    "binary": ("FINALIZE_SYMBOL", "PYSTATE_PTR_DTOR_SYMBOLS", "VERIFIED_PYTHONFMU",
               "FmuBuildError", "cold_catch_blocks", "patch_error_status", "patch_offsets",
               "patch_wrapper_binary", "symbol_offset"),
    "build": ("MODEL_RESOURCE", "SlaveInfo", "build_fmu", "default_project_files",
              "slave_info", "slave_source", "vehicle_slave"),
    "loader": ("RUNTIME_PACKAGES", "PythonEnvironment", "python_environment"),
    "model_description": ("BASE_UNITS", "DEFAULT_EXPERIMENT", "DISPLAY_UNITS",
                          "fix_model_description", "house_problems", "validate"),
}
_WHERE = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_WHERE)


def __getattr__(name):
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(import_module(f"{__name__}.{module}"), name)
