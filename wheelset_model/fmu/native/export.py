"""Build ``WheelsetRailNative.fmu``: the native (C) FMI 2.0 co-simulation FMU.

1. the model is built by the library exactly as the pythonfmu FMU builds it
   (:func:`~wheelset_model.fmu.interface.build_simulation`) and split into its operating-point
   pieces (:func:`~.data.native_model`, checked against the library's matrices);
2. the data go into a generated C file (hexadecimal floating-point literals: the doubles
   exactly), beside the package's C sources and the official FMI 2.0 headers (from fmpy);
3. ``modelDescription.xml``: the pythonfmu FMU's inputs, outputs and value references, the
   build-time parameters as constants with their values (:mod:`.description`);
4. the binary is compiled with the C compiler (``cc`` or ``CC``), linked against the C library
   and libm only, exporting the ``fmi2*`` symbols only, and cross-compiled for win64 with
   mingw-w64 when it is installed (importing Windows' own DLLs only); the FMU is validated.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from importlib import resources as _resources
from pathlib import Path

import numpy as np

from wheelset_model.fmu.binary import FmuBuildError
from wheelset_model.fmu.build import _model_text
from wheelset_model.fmu.interface import MODEL_RESOURCE, VARIABLES, build_simulation, defaults
from wheelset_model.fmu.model_description import validate
from wheelset_model.fmu.native import method
from wheelset_model.fmu.native.data import NativeModel, PoleScan, native_model, pole_scan
from wheelset_model.errors import WheelsetError
from wheelset_model.fmu.native.description import build_constants, model_description
from wheelset_model.fmu.native.description3 import build_description, model_description3
from wheelset_model.rail.nonlinear import MAX_CONTACT_RATE_STEP
from wheelset_model.rail.nonlinear import MAX_SUBSTEP as NONLINEAR_SUBSTEP
from wheelset_model.rail.poles import STABILITY_TOLERANCE
from wheelset_model.rail.terms import MIN_SPEED

MODEL_IDENTIFIER = "WheelsetRailNative"
#: C sources of the runtime (package data), compiled in this order.
#: The numerical core (no model data, no FMI), and with it the version-independent instance
#: (wheelset_instance.h).
NUMERIC_SOURCES = ("wheelset_core.c", "wheelset_contact.c", "wheelset_visc.c",
                   "wheelset_eigen.c", "wheelset_poles.c", "wheelset_pairs.c", "wheelset_qep.c")
CORE_SOURCES = NUMERIC_SOURCES + ("wheelset_instance.c", "wheelset_access.c", "wheelset_state.c")
#: The thin API layer of each FMI version.
API_SOURCES = {2: ("fmi2_wheelset.c",), 3: ("fmi3_wheelset.c", "fmi3_unsupported.c")}
#: The FMI 2.0 FMU's sources (the default build).
SOURCES = CORE_SOURCES + API_SOURCES[2]
HEADERS = ("wheelset_core.h", "wheelset_data.h", "wheelset_instance.h")
DATA_SOURCE = "wheelset_data.c"
FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
               3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}
#: binaries/<platform> folder names of each FMI version.
PLATFORMS = {2: ("linux64", "win64"), 3: ("x86_64-linux", "x86_64-windows")}
#: File name of the FMU of each FMI version.
FMU_NAMES = {2: f"{MODEL_IDENTIFIER}.fmu", 3: f"{MODEL_IDENTIFIER}-fmi3.fmu"}
#: Bound on a tracked pole's error where it decides max_pole_real [1/s], and the safety factor
#: on its first-order residual bound (docs/fmu.md).
POLE_TOLERANCE = 1e-7
POLE_SAFETY = 10.0
#: A pole nearer 0 than this [1/s] is tracked beside the free rotation's zero pole (which is
#: otherwise left out of the tracking: it is 0 at every operating point).
ZERO_SEPARATION = 1e-2
#: Two tracked poles nearer than this (relative) are one pole whose partner was lost.
DUPLICATE_TOLERANCE = 1e-9
#: A tracked pole whose error bound does not converge (near a double pole, where the
#: first-order bound is far larger than the converged value's error) decides nothing while it
#: lies this far left of the largest real part [1/s].
UNDECIDED_MARGIN = 1.0
#: Most poles the runtime tracks (WSN_MAX_CANDIDATES in wheelset_core.h).
MAX_CANDIDATES = 32
CFLAGS = ("-std=c99", "-O3", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror")


def fmi_headers_dir() -> Path:
    """The official FMI headers shipped with fmpy (``fmpy/c-code``)."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def c_source_dir() -> Path:
    return Path(str(_resources.files("wheelset_model.fmu.native") / "c"))


def _array(name: str, a) -> str:
    flat = np.ascontiguousarray(a, float).ravel()
    body = ",\n".join(", ".join(float(x).hex() for x in flat[i:i + 4])
                      for i in range(0, len(flat), 4))
    return f"static const double {name}[{max(len(flat), 1)}] = {{\n{body or '0.0'}\n}};\n"


def data_source(nm: NativeModel, scan: PoleScan, guid: str) -> str:
    """The generated ``wheelset_data.c`` for ``nm``."""
    gamma, _ = method.restricted_approximation(method.ORDER)
    # B and K pieces column by column (the runtime sums columns); M̄ = I in these coordinates
    cols = {"B0_": nm.B0, "B_B11_": nm.B_b11, "B_LAT_": nm.B_lat, "B_N_": nm.B_N, "B_G_": nm.B_G,
            "K0_": nm.K0, "K_N_": nm.K_N, "K_SPIN_": nm.K_spin}
    arrays = {k: v.T for k, v in cols.items()}
    Bz0 = np.array([X @ scan.zero_vector for X in (nm.B0, nm.B_b11, nm.B_lat, nm.B_N, nm.B_G)])
    arrays.update({"Z0_": scan.zero_vector, "BZ0_": Bz0})
    arrays.update({"F_": nm.F, "C_FIXED_": nm.C_fixed, "C_KIN_": nm.C_kin, "C_CREEP_": nm.C_creep,
                   "C_NORMAL_": nm.C_normal, "FC_": nm.Fc,
                   "B_VISC_": nm.B_visc.T, "K_VISC_": nm.K_visc.T,
                   "FRACTIONS_": method.partial_fractions(method.ORDER, gamma)})
    out = ["/* Generated by wheelset_model.fmu.native.export: the model data. Do not edit. */",
           '#include "wheelset_data.h"', ""]
    out += [_array(k, v) for k, v in arrays.items()]
    law = nm.law
    out.append(
        "const wsn_model WSN_MODEL = {\n"
        f"    .m = {nm.m}, .B0 = B0_, .B_b11 = B_B11_, .B_lat = B_LAT_,\n"
        "    .B_N = B_N_, .B_G = B_G_, .K0 = K0_, .K_N = K_N_, .K_spin = K_SPIN_, .F = F_,\n"
        "    .C_fixed = C_FIXED_, .C_kin = C_KIN_, .C_creep = C_CREEP_, .C_normal = C_NORMAL_,\n"
        f"    .law = {{{law['a'].hex()}, {law['b'].hex()}, {law['c'].hex()}, {law['rho'].hex()}}},\n"
        f"    .normal_load = {nm.normal_load.hex()}, .spin_per_speed = {nm.spin_per_speed.hex()},\n"
        f"    .min_speed = {float(MIN_SPEED).hex()}, .max_substep = {method.MAX_SUBSTEP.hex()},\n"
        f"    .order = {method.ORDER}, .gamma = {gamma.hex()}, .fractions = FRACTIONS_,\n"
        f"    .stability_tolerance = {float(STABILITY_TOLERANCE).hex()},\n"
        f"    .track_radius = {scan.track_radius.hex()},\n"
        f"    .has_zero = {int(scan.has_zero)}, .zero_separation = {ZERO_SEPARATION.hex()},\n"
        f"    .duplicate_tolerance = {DUPLICATE_TOLERANCE.hex()},\n"
        f"    .undecided_margin = {UNDECIDED_MARGIN.hex()}, .z0 = Z0_, .Bz0 = BZ0_,\n"
        f"    .pole_tolerance = {POLE_TOLERANCE.hex()},\n"
        f"    .pole_safety = {POLE_SAFETY.hex()}, .Fc = FC_,\n"
        f"    .contact_active = {int(nm.contact_active)}, .loads = {int(nm.loads)},\n"
        f"    .coupling_norm = {nm.coupling_norm.hex()},\n"
        f"    .nl_max_substep = {float(NONLINEAR_SUBSTEP).hex()},\n"
        f"    .nl_rate_step = {float(MAX_CONTACT_RATE_STEP).hex()},\n"
        f"    .visc_re = {nm.visc_factor.real.hex()}, .visc_im = {nm.visc_factor.imag.hex()},\n"
        f"    .B_visc = B_VISC_, .K_visc = K_VISC_,\n"
        f"    .freezing_frequency = {nm.freezing_frequency.hex()}}};\n")
    out.append(f'const char WSN_GUID[] = "{guid}";')
    names = ", ".join(f'"{v.name}"' for v in VARIABLES)
    out.append(f"const char *const WSN_VARIABLE_NAMES[WSN_VARIABLE_COUNT] = {{{names}}};")
    start = defaults()
    out.append(f"const double WSN_START_S0 = {float(start['s0']).hex()};")
    out.append(f"const double WSN_START_V = {float(start['v']).hex()};")
    index = {v.name: i for i, v in enumerate(VARIABLES)}
    reals = [(index[k], v) for k, v in nm.constants.items() if isinstance(v, float)]
    strings = [(index[k], v) for k, v in nm.constants.items() if isinstance(v, str)]
    out.append("const wsn_real_constant WSN_REAL_CONSTANTS[] = {"
               + ", ".join(f"{{{i}, {v.hex()}}}" for i, v in reals) + "};")
    out.append(f"const int WSN_REAL_CONSTANT_COUNT = {len(reals)};")
    out.append("const wsn_string_constant WSN_STRING_CONSTANTS[] = {"
               + ", ".join(f'{{{i}, "{v}"}}' for i, v in strings) + "};")
    out.append(f"const int WSN_STRING_CONSTANT_COUNT = {len(strings)};")
    out.append(f"const unsigned WSN_MODES_VR = {index['modes']};")
    out.append(f"const int WSN_MODES_VALUE = {int(nm.constants['modes'])};")
    return "\n".join(out) + "\n"


def compile_binary(src: Path, out: Path, cc: str | None = None, sources=SOURCES) -> None:
    """Compile the runtime in ``src`` (its files ``sources``) into the shared library ``out``.

    Raises
    ------
    FmuBuildError
        No C compiler, or the compiler's error output.
    """
    cc = cc or os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        raise FmuBuildError([f"C compiler {cc!r} not found: install one (e.g. gcc) or set CC"],
                            "native FMU build")
    files = [str(src / s) for s in tuple(sources) + (DATA_SOURCE,)]
    cmd = [cc, *CFLAGS, "-shared", f"-I{src}", *files,
           "-Wl,--no-undefined", "-o", str(out), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FmuBuildError([f"{' '.join(cmd)} failed:", proc.stderr.strip()], "native FMU build")


#: The win64 cross compiler (mingw-w64: ``apt-get install gcc-mingw-w64-x86-64`` on Debian).
MINGW_CC = "x86_64-w64-mingw32-gcc"
WIN_CFLAGS = ("-std=c99", "-O3", "-Wall", "-Wextra", "-Werror")
#: DLLs a win64 binary may import: Windows' own (the C runtime msvcrt.dll ships with Windows).
WINDOWS_DLLS = frozenset({"kernel32.dll", "msvcrt.dll"})


def compile_windows_binary(src: Path, out: Path, sources=SOURCES) -> bool:
    """Cross-compile the runtime into the win64 DLL ``out`` with mingw-w64 (``MINGW_CC``
    overrides the compiler).  Returns False, with a warning, when no cross compiler is
    installed (the FMU then ships linux64 and its sources only).

    Raises
    ------
    FmuBuildError
        The compiler's error output, or a DLL that imports more than Windows' own DLLs.
    """
    import warnings

    cc = os.environ.get("MINGW_CC", MINGW_CC)
    if shutil.which(cc) is None:
        warnings.warn(f"{cc} not found: the FMU has no win64 binary (Debian: apt-get install "
                      "gcc-mingw-w64-x86-64; the FMU's sources/ build it elsewhere)", stacklevel=2)
        return False
    files = [str(src / s) for s in tuple(sources) + (DATA_SOURCE,)]
    cmd = [cc, *WIN_CFLAGS, "-shared", "-static-libgcc", f"-I{src}", *files,
           "-Wl,--no-undefined", "-o", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise FmuBuildError([f"{' '.join(cmd)} failed:", proc.stderr.strip()], "native FMU build")
    bad = sorted(set(dll_imports(out)) - WINDOWS_DLLS)
    if bad:
        raise FmuBuildError([f"{out.name} imports {', '.join(bad)}: only Windows' own DLLs "
                             f"({', '.join(sorted(WINDOWS_DLLS))}) are allowed"], "native FMU build")
    return True


def dll_imports(path: Path) -> list[str]:
    """The DLLs a PE binary imports (lower case), read with pefile."""
    import pefile

    pe = pefile.PE(str(path), fast_load=True)
    pe.parse_data_directories(directories=[pefile.DIRECTORY_ENTRY["IMAGE_DIRECTORY_ENTRY_IMPORT"]])
    return sorted({e.dll.decode().lower() for e in getattr(pe, "DIRECTORY_ENTRY_IMPORT", [])})


def _package(tmp: Path, data: str, nm: NativeModel, guid: str, fmu: Path, fmi: int,
             windows: bool) -> Path:
    """Sources, binaries and description of FMI version ``fmi`` zipped into ``fmu`` (``tmp``
    holds the model resource and receives the build)."""
    src = tmp / "sources"
    src.mkdir()
    sources = CORE_SOURCES + API_SOURCES[fmi]
    for f in sources + HEADERS:
        shutil.copyfile(c_source_dir() / f, src / f)
    for f in FMI_HEADERS[fmi]:
        shutil.copyfile(fmi_headers_dir() / f, src / f)
    (src / DATA_SOURCE).write_text(data, encoding="utf-8")
    compile_binary(src, tmp / f"{MODEL_IDENTIFIER}.so", sources=sources)
    win = windows and compile_windows_binary(src, tmp / f"{MODEL_IDENTIFIER}.dll", sources)
    xml = model_description(nm, guid, MODEL_IDENTIFIER, sources + (DATA_SOURCE,))
    if fmi == 3:
        xml = model_description3(xml, guid, len(VARIABLES))
        (src / "buildDescription.xml").write_text(
            build_description(MODEL_IDENTIFIER, sources + (DATA_SOURCE,)), encoding="utf-8")
    linux, windows_dir = PLATFORMS[fmi]
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("modelDescription.xml", xml)
        z.write(tmp / f"{MODEL_IDENTIFIER}.so", f"binaries/{linux}/{MODEL_IDENTIFIER}.so")
        if win:
            z.write(tmp / f"{MODEL_IDENTIFIER}.dll", f"binaries/{windows_dir}/{MODEL_IDENTIFIER}.dll")
        for f in sorted(src.iterdir()):
            z.write(f, f"sources/{f.name}")
        # the model it was built from: for the user, and for fmu-poles' direct solution
        z.write(tmp / "res" / MODEL_RESOURCE, f"resources/{MODEL_RESOURCE}")
    return fmu


def build_native_fmu(out_dir: str | Path = ".", *, model_file: str | Path | None = None,
                     preset: str | None = "full", modes: int | None = 16,
                     check: bool = True, windows: bool = True, fmi: int = 2) -> Path:
    """Write ``out_dir/WheelsetRailNative.fmu`` (FMI 2.0) or ``WheelsetRailNative-fmi3.fmu``
    (FMI 3.0) and return its path.

    Parameters
    ----------
    out_dir : path
        Output folder (created).
    model_file : path, optional
        Model file (TOML); default the packaged paper wheelset.
    preset : str
        ``full`` or ``paper``.
    modes : int
        Undamped modes of the reduction basis.
    check : bool
        Validate the FMU (``fmpy.validation`` and our rules); the build fails listing every
        problem.
    windows : bool
        Also cross-compile the win64 binary with mingw-w64 when it is installed (a warning
        when it is not).
    fmi : int
        FMI version, 2 or 3: the same core and variables under the API layer of that version
        (``time`` added as FMI 3.0's independent variable, ``docs/fmu.md``).

    Raises
    ------
    WheelsetError
        Bad model file or parameter (naming each).
    FmuBuildError
        Compiler missing or failing, or the FMU not valid.
    """
    if fmi not in API_SOURCES:
        raise WheelsetError([f"fmi = {fmi!r}: must be 2 or 3 (FMI version)"], "native FMU build")
    values = dict(defaults(), preset=preset or "full", modes=16 if modes is None else modes,
                  discretisation="exact")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "res").mkdir()
        (tmp / "res" / MODEL_RESOURCE).write_bytes(_model_text(model_file))
        lin = build_simulation(values, str(tmp / "res")).model
        nm = native_model(lin, build_constants(lin, values))
        scan = pole_scan(nm)
        if scan.candidates > MAX_CANDIDATES:
            raise FmuBuildError([f"{scan.candidates} poles lie within {scan.track_radius:.4g} 1/s "
                                 f"at some operating point; the runtime tracks {MAX_CANDIDATES}"],
                                "native FMU build")
        data = data_source(nm, scan, "{00000000-0000-0000-0000-000000000000}")
        guid = "{" + str(uuid.UUID(hashlib.sha256(data.encode()).hexdigest()[:32])) + "}"
        fmu = _package(tmp, data_source(nm, scan, guid), nm, guid, out_dir / FMU_NAMES[fmi],
                       fmi, windows)
    if check:
        problems = validate(fmu)
        if problems:
            raise FmuBuildError(problems, "native FMU validation")
    return fmu
