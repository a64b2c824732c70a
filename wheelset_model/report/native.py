"""The report's section on the native FMU: built, validated, its binary's dependencies, and
checked against the exact zero-order hold and the direct poles."""

from __future__ import annotations

from pathlib import Path


def _needed(fmu: Path) -> list[str]:
    import io
    import zipfile

    from elftools.elf.dynamic import DynamicSection
    from elftools.elf.elffile import ELFFile

    with zipfile.ZipFile(fmu) as z:
        data = z.read("binaries/linux64/WheelsetRailNative.so")
    elf = ELFFile(io.BytesIO(data))
    return [t.needed for s in elf.iter_sections() if isinstance(s, DynamicSection)
            for t in s.iter_tags() if t.entry.d_tag == "DT_NEEDED"]


def native_fmu_section(out: Path, model_file, step) -> list[str]:
    """Markdown lines; builds ``out/WheelsetRailNative.fmu``."""
    import fmpy

    from wheelset_model.analysis.identification import compare_fmu_poles
    from wheelset_model.analysis import native_check as nc
    from wheelset_model.fmu import validate
    from wheelset_model.fmu.native import build_native_fmu
    from wheelset_model.units import kmh_to_ms

    step("native FMU: build and check")
    fmu = build_native_fmu(out, model_file=model_file, check=False)
    problems = validate(fmu)
    rows = []
    runs = [("linear contact, s0 and v ramping", nc.ramp_inputs, 1e-3),
            ("the same", nc.ramp_inputs, 1e-4),
            ("nonlinear contact, v ramping, torque sinusoid", nc.nonlinear_inputs, 1e-3),
            ("viscoelastic shaft A = 0.02, s0 and v ramping", nc.viscous_inputs, 1e-3)]
    for what, inputs, h in runs:
        r = nc.native_against_exact(fmu, h=h, steps=300, inputs=inputs)
        rows.append(f"| {what} | {h * 1e3:g} ms | {r['steps']} | {r['output_error']:.2e} | "
                    f"{r['pole_error']:.1e} | {'yes' if r['stable_identical'] else 'NO'} |")
    poles = compare_fmu_poles(fmu, {"s0": 0.009, "v": kmh_to_ms(40.0), "preset": "full"})
    return ["## The native FMU", "",
            f"`{fmu.name}` (`wheelset build-fmu --runtime native`, preset full): fmpy validation: "
            f"{'no problems' if not problems else problems}; platforms (fmpy) "
            f"{', '.join(fmpy.supported_platforms(str(fmu)))}; the linux64 binary needs "
            f"{', '.join(_needed(fmu))} only.", "",
            "Against the Python FMU's runtime with exact zero-order hold, inputs changing at "
            "every step (`analysis.native_check`):", "",
            "| run | step | steps | largest output error / peak | max_pole_real error [1/s] "
            "| stable identical |",
            "|---|---|---|---|---|---|", *rows, "",
            f"Poles identified from it as a black box (`fmu-poles`, linearise, s0 = 0.009, "
            f"40 km/h): {len(poles.direct)} poles, max relative error "
            f"{poles.max_relative_error:.1e}. Method and figures: `docs/fmu.md`.", ""]
