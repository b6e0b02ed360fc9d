"""`sweep`: a parameter sweep of a scene through the dynamics engine, in-process (docs/sweeps.md)."""

from __future__ import annotations

import csv
import io
import json
import os
from pathlib import Path
from typing import Any, Dict, List, Optional, Union

import numpy as np

from . import _native
from ._run import _number

__all__ = ["Sweep", "sweep"]

# Columns of sweep.csv that are text, not numbers.
_TEXT = ("status", "error")


class Sweep:
    """The result of :func:`sweep`.

    - ``table``: ``sweep.csv`` by column: ``index`` (int64), ``status`` and ``error`` (lists of str), each
      parameter and each metric as a float64 array (a missing number is NaN; a parameter whose values are
      not numbers stays a list of its cells);
    - ``runs``: per run in index order ``(index, status, seconds)`` of this call, status ``ok``, ``failed``
      or ``skipped`` (finished before with the same scene);
    - ``failed``: the indices of the failed runs;
    - ``out``: the sweep folder (``sweep.json``, ``sweep.csv``, ``plots/``, ``runs/NNNN/``: each a
      ``dynamics-engine run`` folder).
    """

    def __init__(self, csv_text: str, runs: List[Any], out: str) -> None:
        rows = list(csv.reader(io.StringIO(csv_text)))
        header, body = rows[0], rows[1:]
        self.table: Dict[str, Any] = {}
        for k, name in enumerate(header):
            cells = [r[k] for r in body]
            if name in _TEXT:
                self.table[name] = cells
            elif name == "index":
                self.table[name] = np.array([int(c) for c in cells], dtype=np.int64)
            else:
                try:
                    self.table[name] = np.array([float(c) if c != "" else np.nan for c in cells], dtype=np.float64)
                except ValueError:
                    self.table[name] = cells
        self.runs = [(int(i), str(s), float(t)) for i, s, t in runs]
        self.failed = [i for i, s, _ in self.runs if s == "failed"]
        self.out = out

    def __getitem__(self, column: str) -> Any:
        return self.table[column]

    def __repr__(self) -> str:
        return f"Sweep({len(self.runs)} runs, {len(self.failed)} failed, out={self.out!r})"


def _sweep_text(sweep: Any) -> tuple:
    """The sweep file's text and the path that locates a relative ``scene`` (the working directory for a
    dict or JSON text)."""
    if isinstance(sweep, (str, os.PathLike)) and not str(sweep).lstrip().startswith("{"):
        with open(sweep, encoding="utf-8") as f:
            return f.read(), os.fspath(sweep)
    text = sweep if isinstance(sweep, str) else json.dumps(sweep, allow_nan=False)
    return text, os.path.join(os.getcwd(), "sweep.json")


def check_sweep(sweep: Any) -> int:
    """Check and expand a sweep (path, dict or JSON text) without running it; the number of runs. Raises
    :class:`SceneError` naming the field (``parameters[1].range.count``, ``scene.joints[0].phi.rate``)."""
    text, path = _sweep_text(sweep)
    return _native.check_sweep(text, path)


def sweep(
    sweep: Any,
    out: Union[str, os.PathLike],
    *,
    jobs: int = 1,
    cache_dir: Optional[Union[str, os.PathLike]] = None,
    service: Optional[str] = None,
    figures: bool = False,
    service_connect_timeout: Optional[float] = None,
    service_timeout: Optional[float] = None,
    service_deadline: Optional[float] = None,
    service_attempts: Optional[int] = None,
) -> Sweep:
    """Run a parameter sweep (a sweep file path, a dict or JSON text; docs/sweeps.md) into the folder
    ``out``, ``jobs`` runs at a time, as ``dynamics-engine sweep SWEEP --out OUT --jobs N``: the same
    folder, ``sweep.csv`` and plots; runs finished before with the same scene are skipped, so a sweep that
    was stopped continues. A relative ``scene`` is read beside the sweep file (the working directory for a
    dict). ``figures`` draws each run's figures (off by default, as a sweep's runs are many); the service
    and cache keywords are those of :func:`vamflex.run`. A failed run does not raise: it is listed in
    ``failed`` and in ``table["error"]``. Runs hold no GIL.
    """
    limits = {
        "service_connect_timeout": _number(service_connect_timeout, "service_connect_timeout", float),
        "service_timeout": _number(service_timeout, "service_timeout", float),
        "service_deadline": _number(service_deadline, "service_deadline", float),
        "service_attempts": _number(service_attempts, "service_attempts", int),
    }
    jobs = _number(jobs, "jobs", int)
    text, path = _sweep_text(sweep)
    csv_text, runs = _native.sweep(
        text, path, os.fspath(out), jobs if jobs is not None else 1,
        None if cache_dir is None else os.fspath(cache_dir), service, figures, **limits,
    )
    return Sweep(csv_text, runs, os.fspath(out))
