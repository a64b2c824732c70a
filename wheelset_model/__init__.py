"""wheelset_model: dynamics of a railway wheelset on a rail (FE axle, viscoelastic
material, wheel–rail adhesion, state-space poles, FMI export)."""

from .assembly import SystemMatrices, assemble
from .errors import WheelsetError
from .mesh import Mesh, build_mesh
from .modal import ModalResult, solve_modes
from .parameters import Bearing, Disc, Material, Segment, Wheelset
from .viscoelastic import Kernel, ViscoelasticMaterial
from .viscoelastic_modes import Freezing, ViscoelasticModalResult, solve_viscoelastic_modes

__version__ = "0.1.0"

__all__ = ["Bearing", "Disc", "Material", "Mesh", "ModalResult", "Segment", "SystemMatrices",
           "Wheelset", "WheelsetError", "assemble", "build_mesh", "solve_modes",
           "Kernel", "ViscoelasticMaterial", "Freezing", "ViscoelasticModalResult",
           "solve_viscoelastic_modes"]
