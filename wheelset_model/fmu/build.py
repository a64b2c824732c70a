"""Build the FMI 2.0 co-simulation FMU of a pythonfmu slave: repaired, patched, with our loader,
validated.

1. ``pythonfmu.builder.FmuBuilder.build_FMU`` with a clean copy of the ``wheelset_model`` package
   and the model file in ``resources/``;
2. :func:`~.model_description.fix_model_description` rewrites ``modelDescription.xml``
   (variabilities, initial, units, DefaultExperiment, ModelStructure with the output
   dependencies, state capability flags);
3. the linux64 wrapper is patched (:mod:`.binary`) and put behind the loader (:mod:`.loader`);
4. the result is validated and the build fails listing *every* problem.

Conventions for the slave class (``fmu_src/wheelset_rail.py``) are in ``docs/fmu.md``
(*Writing a slave*): ``UNITS`` (name -> unit or (unit, display unit)), ``DEPENDENCIES`` (output
-> the inputs it depends on directly), descriptions on every interface variable, the four FMU
state methods, the resources layout (``resources/wheelset_model/``, ``resources/model.toml``).
"""

from __future__ import annotations

import importlib.util
import inspect
import os
import shutil
import subprocess
import sys
import tempfile
import warnings
import zipfile
from dataclasses import dataclass
from importlib import resources as _resources
from pathlib import Path
from typing import Iterable

from wheelset_model.fmu.interface import MODEL_RESOURCE
from wheelset_model.fmu.binary import VERIFIED_PYTHONFMU, FmuBuildError, patch_error_status, patch_wrapper_binary
from wheelset_model.fmu.loader import linux_binaries, python_environment
from wheelset_model.fmu.model_description import fix_model_description, validate


@dataclass(frozen=True)
class SlaveInfo:
    """What the build needs to know about the slave class."""

    name: str
    units: dict
    dependencies: dict | None
    can_get_and_set_state: bool
    can_serialize_state: bool


def _overrides(cls, name: str) -> bool:
    from pythonfmu import Fmi2Slave

    return inspect.getattr_static(cls, name) is not inspect.getattr_static(Fmi2Slave, name)


def slave_info(cls) -> SlaveInfo:
    """Units, output dependencies and state capabilities declared by a slave class.

    Raises
    ------
    FmuBuildError
        The byte converters are overridden as plain methods (pythonfmu calls them on the class).
    """
    problems = []
    get_set = _overrides(cls, "_get_fmu_state") and _overrides(cls, "_set_fmu_state")
    conv = [n for n in ("_fmu_state_to_bytes", "_fmu_state_from_bytes") if _overrides(cls, n)]
    for n in conv:
        if not isinstance(inspect.getattr_static(cls, n), (staticmethod, classmethod)):
            problems.append(f"{cls.__name__}.{n}: must be a @staticmethod (pythonfmu calls it on "
                            "the class)")
    if problems:
        raise FmuBuildError(problems, "slave class")
    deps = getattr(cls, "DEPENDENCIES", None)
    return SlaveInfo(cls.__name__, dict(getattr(cls, "UNITS", {}) or {}),
                     None if deps is None else {k: tuple(v) for k, v in deps.items()},
                     get_set, get_set and len(conv) == 2)


def _load_slave_class(slave_file: Path):
    from pythonfmu import Fmi2Slave

    name = f"_wheelset_fmu_slave_{abs(hash(str(slave_file)))}"
    spec = importlib.util.spec_from_file_location(name, slave_file)
    module = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(slave_file.parent))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(slave_file.parent))
    found = {obj: len(inspect.getmro(obj)) for _, obj in inspect.getmembers(module, inspect.isclass)
             if issubclass(obj, Fmi2Slave) and obj is not Fmi2Slave and not inspect.isabstract(obj)
             and obj.__module__ == name}
    if not found:
        raise FmuBuildError(f"{slave_file.name}: no Fmi2Slave subclass", "slave file")
    depth = max(found.values())
    best = [c for c, d in found.items() if d == depth]
    if len(best) > 1:
        raise FmuBuildError(f"{slave_file.name}: several slave classes {best}", "slave file")
    return best[0]


_IGNORE = shutil.ignore_patterns("__pycache__", "*.pyc", "*.pyo", "*.egg-info", ".*")


def default_project_files() -> tuple[Path, ...]:
    """The ``wheelset_model`` package folder: what the slave needs in its resources."""
    return (Path(__file__).resolve().parents[1],)


def slave_source() -> Path:
    """Path of the FMU slave source (``fmu_src/wheelset_rail.py``, installed as
    ``wheelset_model.fmu_slave``)."""
    try:
        return Path(str(_resources.files("wheelset_model.fmu_slave").joinpath("wheelset_rail.py")))
    except ModuleNotFoundError:  # running from a source tree without installing
        return Path(__file__).resolve().parents[2] / "fmu_src" / "wheelset_rail.py"


def vehicle_slave(name: str) -> Path:
    """Path of a vehicle example slave, ``fmu_src/<name>.py`` (``car_body``, ``bogie_drive``),
    installed beside :func:`slave_source`."""
    return slave_source().with_name(f"{name}.py")


def _linux_files(raw: Path, name: str, patch: bool, loader: bool, tmp: Path) -> dict:
    """Replacement files for ``binaries/linux64/`` (empty: keep pythonfmu's)."""
    member = f"binaries/linux64/{name}.so"
    with zipfile.ZipFile(raw) as z:
        if member not in z.namelist():
            return {}
        wrapper = z.read(member)
    if patch:
        wrapper = patch_error_status(patch_wrapper_binary(wrapper))
    if not loader:
        return {member: wrapper}
    env = python_environment()
    if not env.libpython:
        warnings.warn(f"{env.executable} has no shared libpython: the FMU will run in Python "
                      "hosts only, not in compiled co-simulation hosts", stacklevel=3)
    files = linux_binaries(name, wrapper, env, tmp)
    return {f"binaries/linux64/{k}": v for k, v in files.items()}


#: Folders of pythonfmu's FMU left out: its win64 wrapper is neither patched, nor behind our
#: loader, nor tested here, so the FMU does not advertise that platform (docs/fmu.md).
UNTESTED_PLATFORMS = ("binaries/win64/", "binaries/darwin64/", "binaries/linux32/",
                      "binaries/win32/")


def _rewrite_zip(src: Path, dst: Path, xml: str, members: dict[str, bytes]) -> None:
    """``src`` with the model description replaced, ``members`` (name -> bytes) added or
    replaced and the binaries of :data:`UNTESTED_PLATFORMS` left out."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "modelDescription.xml":
                data = xml.encode("utf-8")
            elif item.filename in members or item.filename.startswith(UNTESTED_PLATFORMS):
                continue
            zout.writestr(item.filename, data, compress_type=zipfile.ZIP_DEFLATED)
        for name, data in members.items():
            zout.writestr(name, data, compress_type=zipfile.ZIP_DEFLATED)


def _kernel_cache_members(stage: Path) -> dict[str, bytes]:
    """Zip members of the kernels' cache (pythonfmu's builder leaves ``__pycache__`` out)."""
    cache = stage / "wheelset_model" / "stepping" / "__pycache__"
    return {f"resources/{f.relative_to(stage).as_posix()}": f.read_bytes()
            for f in sorted(cache.glob("*.nb[ic]"))}


def _model_text(model_file) -> bytes:
    """The model file's bytes, after checking it makes a wheelset on the rail (every problem
    named before anything is built)."""
    from wheelset_model.axle.modelfile import DEFAULT_MODEL_NAME, load_model
    from wheelset_model.axle.parameters import require_wheels

    require_wheels(load_model(model_file), "the FMU",
                   source=str(model_file or DEFAULT_MODEL_NAME))
    if model_file is None:
        return _resources.files("wheelset_model.data").joinpath(DEFAULT_MODEL_NAME).read_bytes()
    return Path(model_file).read_bytes()


def _stage(stage: Path, project_files, model_text: bytes) -> list[Path]:
    staged = []
    for p in (default_project_files() if project_files is None else project_files):
        p = Path(p)
        target = stage / p.name
        if p.is_dir():
            shutil.copytree(p, target, ignore=_IGNORE)
        else:
            shutil.copy2(p, target)
        staged.append(target)
    (stage / MODEL_RESOURCE).write_bytes(model_text)
    ship_compiled_kernels(stage)
    return staged + [stage / MODEL_RESOURCE] + _native_stepper(stage)


def _native_stepper(stage: Path) -> list[Path]:
    """The native FMU's C core compiled for the Python FMU's fast linear steps
    (:mod:`wheelset_model.fmu.native.stepper`), when a C compiler is at hand; otherwise a
    warning, and the FMU's fast discretisation interpolates over boxes."""
    import warnings

    from wheelset_model.errors import WheelsetError
    from wheelset_model.fmu.native.stepper import LIBRARY, compile_library

    try:
        return [compile_library(stage / LIBRARY)]
    except WheelsetError as exc:
        warnings.warn(f"the FMU has no native stepper ({exc}); its fast discretisation "
                      "interpolates over boxes", stacklevel=3)
        return []


def ship_compiled_kernels(stage: Path) -> None:
    """Put the compiled time-stepping kernels (Numba's on-disk cache, keyed by the source's
    content, the Numba version and the CPU) beside the staged copy of
    ``wheelset_model/stepping/kernels.py``, so that the FMU does not compile them at its first
    step (about 10 s): the building interpreter's cache is copied, then the staged copy is
    warmed up in a subprocess (which loads it, or compiles what is missing).  Without Numba,
    or when the staged tree has no kernels, nothing is done."""
    staged = stage / "wheelset_model" / "stepping" / "kernel_cache.py"
    if not staged.is_file():
        return
    from wheelset_model.stepping import kernel_cache
    from wheelset_model.stepping.jit import COMPILED

    if not COMPILED:
        return
    kernel_cache.warm_up()
    cache = staged.parent / "__pycache__"
    cache.mkdir(exist_ok=True)
    source = Path(kernel_cache.__file__).parent
    if all((source / f.name).read_bytes() == f.read_bytes() for f in staged.parent.glob("*.py")):
        for f in kernel_cache.cache_files():
            shutil.copy2(f, cache)
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "WHEELSET_NO_JIT")}
    code = ("import sys; sys.path.insert(0, sys.argv[1]); "
            "from wheelset_model.stepping import kernel_cache; kernel_cache.warm_up()")
    done = subprocess.run([sys.executable, "-c", code, str(stage)], env=env,
                          capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        raise FmuBuildError([f"compiling the time-stepping kernels failed: "
                             f"{done.stderr.strip().splitlines()[-1:]}"], "kernels")


def _pythonfmu_build(slave_file: Path, dest: Path, staged: list[Path]) -> Path:
    from pythonfmu.builder import FmuBuilder

    # pythonfmu imports the slave by its stem through sys.path and leaves both behind; a
    # stale module of the same stem would give it the wrong class.
    stem, saved_path = slave_file.stem, list(sys.path)
    sys.modules.pop(stem, None)
    try:
        return Path(FmuBuilder.build_FMU(slave_file, dest=dest, project_files=staged))
    finally:
        sys.modules.pop(stem, None)
        sys.path[:] = saved_path


def build_fmu(slave_file: str | Path, out_dir: str | Path = ".",
              project_files: Iterable[str | Path] | None = None,
              model_file: str | Path | None = None, *, patch: bool = True,
              fix: bool = True, check: bool = True, loader: bool = True) -> Path:
    """Build the co-simulation FMU of a pythonfmu slave, repaired, patched and validated.

    Parameters
    ----------
    slave_file : path
        Python file with exactly one (most derived) ``Fmi2Slave`` subclass.
    out_dir : path
        Folder for ``<ModelName>.fmu`` (created if missing; an existing FMU is replaced).
    project_files : iterable of paths, optional
        Files and folders copied into ``resources/``. Default: the ``wheelset_model`` package.
    model_file : path, optional
        Model file (TOML) stored as ``resources/model.toml``; default the packaged
        ``paper_wheelset.toml``.
    patch, fix, check, loader : bool
        Patch the linux64 wrapper, fix the model description, validate and raise, put the
        loader in front of the wrapper. Only tests switch these off, to show what each is for.

    Returns
    -------
    pathlib.Path
        The FMU file.

    Raises
    ------
    FmuBuildError
        Unverified pythonfmu version, bad slave declarations, no C compiler or Python headers
        for the loader, or any remaining validation problem (all listed).
    """
    import pythonfmu

    if patch and pythonfmu.__version__ not in VERIFIED_PYTHONFMU:
        raise FmuBuildError(
            f"pythonfmu {pythonfmu.__version__}: the binary patches were verified only on "
            f"{', '.join(VERIFIED_PYTHONFMU)}; re-check the exit behaviour (docs/fmu.md) before "
            "adding this version to VERIFIED_PYTHONFMU", "pythonfmu version")
    slave_file = Path(slave_file).resolve()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    info = slave_info(_load_slave_class(slave_file))
    model_text = _model_text(model_file)
    with tempfile.TemporaryDirectory(prefix="wheelset_fmu_") as tmp:
        tmp = Path(tmp)
        (tmp / "stage").mkdir()
        raw = _pythonfmu_build(slave_file, tmp / "raw",
                               _stage(tmp / "stage", project_files, model_text))
        with zipfile.ZipFile(raw) as z:
            xml = z.read("modelDescription.xml").decode("utf-8")
        if fix:
            xml = fix_model_description(xml, info.units, dependencies=info.dependencies,
                                        can_get_and_set_state=info.can_get_and_set_state,
                                        can_serialize_state=info.can_serialize_state)
        members = {**_linux_files(raw, raw.stem, patch, loader, tmp),
                   **_kernel_cache_members(tmp / "stage")}
        dest = out_dir / raw.name
        _rewrite_zip(raw, tmp / raw.name, xml, members)
        shutil.move(tmp / raw.name, dest)
    if check:
        problems = validate(dest)
        if problems:
            raise FmuBuildError(problems, f"{dest.name} does not conform")
    return dest
