"""Optional matplotlib helpers (``pip install matplotlib``): a recovered field over the section, a run's
time series, a stiffness surface. Each draws into ``ax`` (a new figure's axes when omitted) and returns it."""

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


def section(
    sec: Section,
    recovery: Optional[Recovery] = None,
    field: str = "stress_beam_11",
    ax: Any = None,
    **scatter: Any,
) -> Any:
    """The Gauss-point values of a recovered field over the section's (x2, x3) plane.

    ``field`` is ``{strain|stress}_{beam|material}_{11|22|33|23|13|12}`` (Pa for stresses); ``recovery``
    defaults to ``sec.recover(strains=[0, 0, 0, 0, 1e-3, 0])`` (a unit-ish κ2)."""
    if recovery is None:
        recovery = sec.recover(strains=[0, 0, 0, 0, 1e-3, 0])
    name, comp = field.rsplit("_", 1)
    values = recovery.gauss[name][:, _VOIGT[comp]]
    ax = _axes(ax)
    x2, x3 = recovery.gauss["position"].T
    art = ax.scatter(x2, x3, c=values, s=scatter.pop("s", 6), **scatter)
    ax.set_aspect("equal")
    ax.set_xlabel("x2 (m)")
    ax.set_ylabel("x3 (m)")
    ax.set_title(field)
    ax.figure.colorbar(art, ax=ax)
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
