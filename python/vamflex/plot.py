"""Optional matplotlib helpers (``pip install matplotlib``): a recovered field over the section, a run's
time series, a stiffness surface. Each draws into ``ax`` (a new figure's axes when omitted) and returns it;
``ax.figure.savefig("name.png")`` writes it."""

from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np

from ._run import Run
from ._section import Recovery, Section

__all__ = ["section", "time_series", "surface"]

_VOIGT = {"11": 0, "22": 1, "33": 2, "23": 3, "13": 4, "12": 5}


def _axes(ax: Any) -> Any:
    if ax is not None:
        return ax
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("vamflex.plot needs matplotlib: pip install matplotlib") from e
    return plt.figure().add_subplot()


def _corners(n_nodes: int) -> int:
    """Corner count of an element with ``n_nodes`` nodes: triangles have 3 or 6, quadrilaterals 4, 8, 9 or
    16 (corners come first in every kind, counter-clockwise: docs/http-api.md)."""
    return 3 if n_nodes in (3, 6) else 4


def section(
    sec: Section,
    recovery: Optional[Recovery] = None,
    field: str = "stress_beam_11",
    ax: Any = None,
    points: bool = False,
    **polys: Any,
) -> Any:
    """A recovered field over the section's (x2, x3) plane: one filled polygon per element (its corners),
    coloured by the Gauss-weighted mean of the field over the element, with a colour bar.

    ``field`` is ``{strain|stress}_{beam|material}_{11|22|33|23|13|12}`` (Pa for stresses); ``recovery``
    defaults to ``sec.recover(strains=[0, 0, 0, 0, 1e-3, 0])`` (κ2 = 1e-3 1/m). ``points=True`` also marks
    the Gauss points. Other keywords go to the ``PolyCollection`` (``cmap``, ``edgecolor``…)."""
    from matplotlib.collections import PolyCollection

    if recovery is None:
        recovery = sec.recover(strains=[0, 0, 0, 0, 1e-3, 0])
    name, comp = field.rsplit("_", 1)
    if name not in ("strain_beam", "stress_beam", "strain_material", "stress_material") or comp not in _VOIGT:
        raise ValueError(f"unknown field {field!r} (e.g. stress_beam_11, strain_material_12)")
    g, nd = recovery.gauss, recovery.nodes
    n_el = int(nd["element"].max()) + 1 if len(nd["element"]) else 0
    # Element means weighted by the Gauss weights (the element's area share of each point).
    w = g["weight"]
    values = np.bincount(g["element"], w * g[name][:, _VOIGT[comp]], n_el) / np.bincount(g["element"], w, n_el)
    starts = np.flatnonzero(np.r_[True, nd["element"][1:] != nd["element"][:-1]])
    ends = np.r_[starts[1:], len(nd["element"])]
    verts = [nd["position"][a : a + _corners(b - a)] for a, b in zip(starts, ends)]
    ax = _axes(ax)
    polys.setdefault("edgecolor", "0.3")
    polys.setdefault("linewidths", 0.3)
    art = PolyCollection(verts, array=values, **polys)
    ax.add_collection(art)
    if points:
        ax.scatter(*g["position"].T, s=2, c="k")
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("x2 (m)")
    ax.set_ylabel("x3 (m)")
    ax.set_title(field)
    ax.figure.colorbar(art, ax=ax, label="Pa" if name.startswith("stress") else "")
    return ax


def time_series(run: Run, columns: Optional[Sequence[str]] = None, ax: Any = None) -> Any:
    """Sensor columns of a run against time (all columns when ``columns`` is omitted)."""
    ax = _axes(ax)
    for c in columns if columns is not None else run.columns:
        ax.plot(run.t, run[c], label=c)
    ax.set_xlabel("t (s)")
    ax.legend()
    return ax


def surface(x: np.ndarray, y: np.ndarray, z: np.ndarray, labels: Sequence[str] = ("", "", ""), ax: Any = None) -> Any:
    """Filled contours of ``z`` (ny, nx) over the grid ``x`` (nx,), ``y`` (ny,)."""
    ax = _axes(ax)
    art = ax.contourf(x, y, z, levels=20)
    ax.figure.colorbar(art, ax=ax, label=labels[2])
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    return ax
