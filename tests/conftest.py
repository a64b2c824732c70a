import pytest

from wheelset_model._threads import blas_threads


@pytest.fixture(autouse=True, scope="session")
def _single_threaded_blas():
    with blas_threads(1):
        yield

from wheelset_model import Material, Segment, Wheelset


def uniform_beam(length=10.0, D=0.05, d=0.0, n=20, bearings=(), discs=(), material=None):
    """A uniform shaft split into ``n`` elements."""
    mat = material or Material()
    return Wheelset(mat, (Segment(length, D, d, n),), tuple(discs), tuple(bearings), name="beam")


@pytest.fixture
def beam():
    return uniform_beam


@pytest.fixture(scope="session")
def default_matrices():
    from wheelset_model import assemble
    from wheelset_model.modelfile import default_model

    return assemble(default_model())


@pytest.fixture(scope="session")
def default_modes(default_matrices):
    from wheelset_model import solve_modes

    return solve_modes(default_matrices, count=12)


@pytest.fixture(scope="session")
def wheelset_fmu(tmp_path_factory):
    """WheelsetRail.fmu built once for the session (into a temporary folder)."""
    pytest.importorskip("pythonfmu")
    from pathlib import Path

    from wheelset_model.fmu_build import build_fmu

    slave = Path(__file__).resolve().parents[1] / "fmu_src" / "wheelset_rail.py"
    return build_fmu(slave, tmp_path_factory.mktemp("fmu"))
