"""`Section`: the analysed cross-section, the same interface in-process and through a service."""

from __future__ import annotations

import json
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _native
from .errors import InputError, StrainError

__all__ = ["Section", "Recovery", "analyze", "MODELS", "OUTPUTS"]

MODELS = ("linear", "trapeze", "exact")
OUTPUTS = ("forces", "tangent", "secant")

_ARRAYS = (
    "timoshenko_stiffness",
    "classical_stiffness",
    "mass_matrix",
    "mass_center",
    "tension_center",
    "shear_center",
)


def _as_array(value: Any) -> Any:
    """Nested lists of numbers become float64 arrays; dicts are converted member by member."""
    if isinstance(value, dict):
        return {k: _as_array(v) for k, v in value.items()}
    if isinstance(value, list) and value and all(isinstance(v, (int, float, list)) for v in value):
        try:
            return np.array(value, dtype=np.float64)
        except ValueError:
            return value
    return value


def _strains(strains: Any, name: str = "strains") -> Tuple[np.ndarray, bool]:
    """``(n, 6)`` float64 C-contiguous states (a view when the input already is one) and whether the
    input was a single ``(6,)`` state."""
    try:
        a = np.ascontiguousarray(strains, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise StrainError(f"not an array of numbers: {e}", "invalid_request", name) from None
    single = a.ndim == 1
    if single:
        a = a.reshape(1, -1)
    if a.ndim != 2 or a.shape[1] != 6:
        raise StrainError(
            f"expected states of 6 components [γ11, 2γ12, 2γ13, κ1, κ2, κ3] as an (n, 6) array, got shape {np.shape(strains)}",
            "wrong_length",
            name,
        )
    return a, single


def _outputs(outputs: Union[str, Sequence[str]]) -> Tuple[Tuple[str, ...], bool]:
    if isinstance(outputs, str):
        names, one = (outputs,), True
    else:
        names, one = tuple(outputs), False
    if not names:
        raise InputError("name at least one of forces, tangent, secant", "no_outputs", "outputs")
    for i, n in enumerate(names):
        if n not in OUTPUTS:
            raise InputError(
                f"unknown output {n!r} (expected forces, tangent, secant)", "unknown_output", f"outputs[{i}]"
            )
    return names, one


def _out_arrays(
    out: Any, names: Tuple[str, ...], one: bool, strains: np.ndarray, single: bool
) -> Dict[str, np.ndarray]:
    """The ``out=`` arrays of ``Section.stiffness`` as the backend's keywords ``out_forces`` …, each checked
    (float64, C-contiguous, writeable, the output's shape, no memory shared with ``strains`` or another
    output) and viewed as ``(n, 6)`` / ``(n, 6, 6)``."""
    n = len(strains)
    if out is None:
        return {}
    if one:
        given, fields = [out], ["out"]
    else:
        if isinstance(out, np.ndarray) or not isinstance(out, Sequence):
            raise InputError(
                f"expected a sequence of {len(names)} arrays, one per output", "invalid_out", "out"
            )
        given, fields = list(out), [f"out[{k}]" for k in range(len(out))]
        if len(given) != len(names):
            raise InputError(
                f"expected {len(names)} arrays, one per output, got {len(given)}", "invalid_out", "out"
            )
    targets: Dict[str, np.ndarray] = {}
    for name, a, field in zip(names, given, fields):
        tail = (6,) if name == "forces" else (6, 6)
        shape = tail if single else (n, *tail)
        if not isinstance(a, np.ndarray):
            raise InputError(f"expected a numpy array, got {type(a).__name__}", "invalid_out", field)
        problem = None
        if a.dtype != np.float64:
            problem = f"dtype is {a.dtype}, expected float64"
        elif a.shape != shape:
            problem = f"shape is {a.shape}, expected {shape} for {name}"
        elif not a.flags.c_contiguous:
            problem = "not C-contiguous"
        elif not a.flags.writeable:
            problem = "read-only"
        elif np.may_share_memory(a, strains):
            problem = "shares memory with strains"
        elif any(np.may_share_memory(a, b) for b in targets.values()):
            problem = "shares memory with another output"
        if problem is not None:
            raise InputError(problem, "invalid_out", field)
        key = f"out_{name}"
        if key in targets:
            raise InputError(f"{name} is named twice in outputs", "invalid_out", field)
        targets[key] = a.reshape((n, *tail))
    return targets


def _model(model: str) -> str:
    if model not in MODELS:
        raise InputError(f"unknown model {model!r} (expected linear, trapeze or exact)", "unknown_model", "model")
    return model


class Recovery:
    """3-D strains and stresses over the section for one 1-D state (``Section.recover``).

    Point arrays, one row per point, Gauss points of every element first (``gauss``) and the element nodes
    (``nodes``) as separate sets; each set is a dict with

    - ``element`` (m,) int64: the element index;
    - ``position`` (m, 2): ``[x2, x3]``, m;
    - ``weight`` (m,): Gauss weight times Jacobian, m² (Gauss points: ``sum(weight * stress)`` integrates
      over the section); ``node`` (m,) int64: the global node index (nodes);
    - ``strain_beam``, ``stress_beam``, ``strain_material``, ``stress_material`` (m, 6): Voigt order
      ``[11, 22, 33, 23, 13, 12]``, engineering shear strains, stresses in Pa; beam axes (x1, x2, x3) or the
      element's material axes (1 fibre, 2 in-plane transverse, 3 ply normal).

    With ``model="exact"`` each set also has ``warping`` (m, 3), the section's warping ``[w1, w2, w3]`` (m), and
    ``traction`` (m, 3), the traction on the section per unit reference area (Pa); strains are then
    Green–Lagrange and stresses second Piola–Kirchhoff (docs/theory/recovery.md §4).

    With ``model="trapeze"`` each set also has ``traction`` (m, 3): ``[σ11, σ12, σ13]`` plus the trapeze part's
    axial stress along the tilted fibre (docs/theory/recovery.md §5), and ``correction_forces`` (6,) holds the
    forces of the law's cubic correction, which has no field (``None`` for the other models).

    ``model`` (``"linear"``, ``"exact"`` or ``"trapeze"``); ``strains``, ``forces`` (6,): the 1-D state used
    (given, or derived with K6; the exact or trapeze law's forces for those models); ``force_derivatives`` (6,).
    """

    def __init__(self, answer: Mapping[str, Any]) -> None:
        self.model: str = answer.get("model", "linear")
        self.strains = np.array(answer["strains"], dtype=np.float64)
        self.forces = np.array(answer["forces"], dtype=np.float64)
        self.force_derivatives = np.array(answer["force_derivatives"], dtype=np.float64)
        corr = answer.get("correction_forces")
        self.correction_forces = None if corr is None else np.array(corr, dtype=np.float64)
        self.gauss = self._points(answer["elements"], "gauss_points", "weight")
        self.nodes = self._points(answer["elements"], "nodes", "node")

    @staticmethod
    def _points(elements: Sequence[Mapping[str, Any]], key: str, extra: str) -> Dict[str, np.ndarray]:
        rows = [(el["element"], p) for el in elements for p in el[key]]
        out: Dict[str, np.ndarray] = {
            "element": np.array([e for e, _ in rows], dtype=np.int64),
            "position": np.array([p["position"] for _, p in rows], dtype=np.float64).reshape(-1, 2),
        }
        dtype = np.float64 if extra == "weight" else np.int64
        out[extra] = np.array([p[extra] for _, p in rows], dtype=dtype)
        for f in ("strain_beam", "stress_beam", "strain_material", "stress_material"):
            out[f] = np.array([p[f] for _, p in rows], dtype=np.float64).reshape(-1, 6)
        for f in ("warping", "traction"):
            if rows and f in rows[0][1]:
                out[f] = np.array([p[f] for _, p in rows], dtype=np.float64).reshape(-1, 3)
        return out

    def resultants(self) -> np.ndarray:
        """``F = ∫ t dA``, ``M = ∫ y × t dA`` of the Gauss points (order ``[F1, F2, F3, M1, M2, M3]``, N and
        N·m): equal to ``forces`` for a correct recovery. Linear: ``t = [σ11, σ12, σ13]`` and
        ``y = (0, x2, x3)``; exact: the points' ``traction`` and ``y = (w1, x2 + w2, x3 + w3)``; trapeze: the
        points' ``traction``, ``y = (0, x2, x3)``, plus ``correction_forces``."""
        g = self.gauss
        w, (x2, x3), s = g["weight"], g["position"].T, g["stress_beam"]
        t = g["traction"] if "traction" in g else s[:, [0, 5, 4]]
        u = g["warping"] if "warping" in g else np.zeros((len(w), 3))
        y = np.stack([u[:, 0], x2 + u[:, 1], x3 + u[:, 2]], axis=1)
        m = np.cross(y, t)
        r = np.concatenate([w @ t, w @ m])
        return r if self.correction_forces is None else r + self.correction_forces


class Section:
    """An analysed cross-section (``vamflex.analyze`` in-process, or ``Client.analyze`` through a service).

    Properties are about the mesh origin unless the name says otherwise, as float64 arrays named as the
    JSON properties (docs/http-api.md):

    - ``timoshenko_stiffness`` (6, 6): rows ``[F1, F2, F3, M1, M2, M3]`` (N, N·m), columns
      ``[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`` (–, 1/m);
    - ``classical_stiffness`` (4, 4): Euler–Bernoulli, ``[F1, M1, M2, M3]`` x ``[γ11, κ1, κ2, κ3]``;
    - ``mass_matrix`` (6, 6): per unit length on ``[v1, v2, v3, ω1, ω2, ω3]``;
    - ``mass_per_length`` (kg/m), ``area`` (m²), ``principal_bending_angle_deg`` (degrees in (−90, 90],
      from x2 to the first principal bending axis, VABS's definition: bending uncoupled with extension and
      twist free): floats;
    - ``mass_center``, ``tension_center``, ``shear_center`` (2,): ``[x2, x3]`` in m;
    - ``mesh_stats``: dict ``{nodes, elements, dofs, element_types}``.

    ``properties`` is the whole JSON object as parsed (lists, not arrays); ``id`` the content hash
    (SHA-256 hex) the service and the CLI give the same mesh.
    """

    def __init__(self, backend: Any, properties: Mapping[str, Any], section_id: Optional[str] = None) -> None:
        self._backend = backend
        self._id = section_id
        self.properties: Dict[str, Any] = dict(properties)
        for name in _ARRAYS:
            setattr(self, name, np.array(self.properties[name], dtype=np.float64))
        self.mass_per_length: float = float(self.properties["mass_per_length"])
        self.area: float = float(self.properties["area"])
        self.principal_bending_angle_deg: float = float(self.properties["principal_bending_angle_deg"])
        self.mesh_stats: Dict[str, Any] = dict(self.properties["mesh_stats"])

    @property
    def id(self) -> str:
        """The section's content id (hex SHA-256 of the canonical mesh, the options and the solver version)."""
        if self._id is None:
            self._id = self._backend.id
        return self._id

    @property
    def remote(self) -> bool:
        """True when the section lives in a service (``vamflex.Client``)."""
        return not isinstance(self._backend, _native.Section)

    def __repr__(self) -> str:
        return f"Section(id={self.id[:12]}…, area={self.area:.6g} m², {self.mesh_stats['elements']} elements)"

    def stiffness(
        self,
        strains: Any,
        model: str = "trapeze",
        outputs: Union[str, Sequence[str]] = OUTPUTS,
        *,
        out: Union[None, np.ndarray, Sequence[np.ndarray]] = None,
    ) -> Union[np.ndarray, Tuple[np.ndarray, ...]]:
        """Evaluate the sectional law at strain states.

        ``strains``: ``(n, 6)`` (or one ``(6,)`` state) ``[γ11, 2γ12, 2γ13, κ1, κ2, κ3]`` (–, 1/m), about the
        mesh origin; a float64 C-contiguous array is used in place, anything else is converted once.
        ``model``: ``linear`` (``K6 e``), ``trapeze`` (the closed-form law with the trapeze effect) or
        ``exact`` (the nonlinear section solve; slow). ``outputs``: a name or a sequence of names among
        ``forces`` ((n, 6): ``[F1, F2, F3, M1, M2, M3]``, N and N·m), ``tangent`` ((n, 6, 6): ``∂f/∂e``) and
        ``secant`` ((n, 6, 6): ``S_NL`` with ``S_NL(e) e = f(e)``).

        Returns the one array asked for when ``outputs`` is a string, else a tuple in the order of
        ``outputs``; a single ``(6,)`` state gives ``(6,)`` and ``(6, 6)`` arrays. In-process the
        evaluation runs without the GIL (states in parallel above 4096) and writes straight into the
        returned arrays. Raises :class:`StrainError` naming ``strains[i][k]`` for a non-finite or
        out-of-range component.

        ``out``: arrays to write the results into instead of new ones, shaped as the result (one array when
        ``outputs`` is a string, else a sequence in the order of ``outputs``); each must be a writeable
        float64 C-contiguous array of exactly the output's shape that shares no memory with ``strains`` or
        another output (else :class:`InputError` naming ``out`` or ``out[k]``). They are returned, and are
        written only when the call succeeds. Through a service the parsed answer is copied into them.
        """
        a, single = _strains(strains)
        names, one = _outputs(outputs)
        targets = _out_arrays(out, names, one, a, single)
        res = self._backend.stiffness(a, _model(model), list(names), **targets)
        by_name = dict(zip(OUTPUTS, res))
        if out is not None:
            # The caller's own arrays, in their own shape (a single state's (6,) and (6, 6)).
            given = (out,) if one else tuple(out)
            return given[0] if one else given
        picked = tuple(by_name[n][0] if single else by_name[n] for n in names)
        return picked[0] if one else picked

    def law(self) -> Dict[str, Any]:
        """The data of the closed-form laws (``GET /v1/sections/{id}/law``): ``section_id``,
        ``solver_version``, ``local_models``, ``timoshenko_stiffness`` (6, 6), ``classical_stiffness`` (4, 4)
        and ``trapeze``: ``{format, k6 (6, 6), s_hat (11, 11) over ε̂ = (γ11, κ1, κ2, κ3, ε_NL[0..7]),
        d_t (6, 6, 6) the symmetric cubic correction, h_nl (6, 6) = ∇²u_NL(0), radius (m)}``."""
        return _as_array(json.loads(self._backend.law_json()))

    def recover(
        self,
        strains: Any = None,
        forces: Any = None,
        strain_derivatives: Any = None,
        model: str = "linear",
    ) -> Recovery:
        """3-D strain and stress over the section from one 1-D state: exactly one of ``strains``
        (``[γ11, 2γ12, 2γ13, κ1, κ2, κ3]``) or ``forces`` (``[F1, F2, F3, M1, M2, M3]``, N, N·m), optionally
        the strains' x1-derivatives (1/m, 1/m²). Without derivatives the field is the Saint-Venant central
        solution. ``model="exact"`` returns the field of the ``exact`` law at ``strains`` (Green–Lagrange
        strain, second Piola–Kirchhoff stress, warping and traction; docs/theory/recovery.md §4),
        ``model="trapeze"`` the consistent field of the ``trapeze`` law (the linear field plus the trapeze
        terms, traction and the cubic correction's forces; §5). Returns a :class:`Recovery`."""
        body: Dict[str, Any] = {} if model == "linear" else {"model": model}
        for name, v in (("strains", strains), ("forces", forces), ("strain_derivatives", strain_derivatives)):
            if v is not None:
                a = np.asarray(v, dtype=np.float64)
                if a.shape != (6,):
                    raise StrainError(f"expected 6 components, got shape {a.shape}", "wrong_length", name)
                bad = np.flatnonzero(~np.isfinite(a))
                if bad.size:
                    k = int(bad[0])
                    raise StrainError(f"component is not a finite number ({a[k]})", "not_finite", f"{name}[{k}]")
                body[name] = a.tolist()
        return Recovery(json.loads(self._backend.recover_json(json.dumps(body))))


def analyze(mesh: Any, **options: Any) -> Section:
    """Analyse a cross-section in-process: ``mesh`` is a :class:`vamflex.Mesh`, a dict in the Mesh JSON form,
    its JSON text, or a path to a mesh file (JSON or Gmsh ``.msh`` via :func:`vamflex.read_mesh`).
    ``options`` are the analysis options of ``POST /v1/sections`` (none in this version: any keyword is
    rejected with an :class:`InputError` naming ``options.NAME``). The analysis runs without the GIL."""
    import os

    if isinstance(mesh, os.PathLike) or (isinstance(mesh, str) and not mesh.lstrip().startswith("{")):
        mesh = _native.read_mesh(mesh)
    elif not isinstance(mesh, _native.Mesh):
        mesh = _native.Mesh(mesh)
    native, props = _native.analyze(mesh, options or None)
    return Section(native, json.loads(props))
