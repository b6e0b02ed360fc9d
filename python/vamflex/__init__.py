"""vamflex: cross-section analysis, sectional laws, 3-D recovery and flexible multibody beam dynamics.

The same library code as the ``section-service`` and ``dynamics-engine`` programs, in-process::

    import vamflex
    mesh = vamflex.mesh.rectangle(0.26833, 0.26833, 10, 10, vamflex.mesh.isotropic(555.55556e6, -0.28, 44.44444))
    s = vamflex.analyze(mesh)
    s.timoshenko_stiffness            # (6, 6) about the mesh origin
    f, k = s.stiffness(strains, model="trapeze", outputs=("forces", "tangent"))   # (n, 6), (n, 6, 6)

Conventions (docs/conventions.md, docs/python.md): SI units; strains ``[γ11, 2γ12, 2γ13, κ1, κ2, κ3]``,
forces ``[F1, F2, F3, M1, M2, M3]``; matrices as float64 arrays, row-major; 3-D strains and stresses in
Voigt order ``[11, 22, 33, 23, 13, 12]`` with engineering shear strains.
"""

from . import blade, errors, mesh
from ._native import SOLVER_VERSION, Mesh, read_mesh
from ._native import __version__
from ._run import Run, check_scene, run
from ._sweep import Sweep, check_sweep, sweep
from ._section import MODELS, OUTPUTS, Recovery, Section, analyze
from .blade import Blade, read_blade
from .client import Client
from .errors import (
    ComputationError,
    InputError,
    MeshError,
    RunError,
    SceneError,
    ServiceError,
    StrainError,
    UnknownSectionError,
    VamflexError,
)

__all__ = [
    "Mesh", "read_mesh", "mesh", "blade", "Blade", "read_blade", "analyze", "Section", "Recovery", "run", "Run", "check_scene", "sweep", "Sweep", "check_sweep", "Client",
    "errors", "VamflexError", "InputError", "MeshError", "StrainError", "SceneError", "ComputationError",
    "RunError", "UnknownSectionError", "ServiceError", "MODELS", "OUTPUTS", "SOLVER_VERSION", "__version__",
]
