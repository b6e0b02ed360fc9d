"""`run`: a scene through the dynamics engine, in-process."""

from __future__ import annotations

import json
import os
from typing import Any, Callable, Dict, List, Optional, Union

import numpy as np

from . import _native
from .errors import RunError

__all__ = ["Run", "run", "check_scene"]

Progress = Union[bool, Callable[[float, float], Any], None]


class Run:
    """The result of :func:`run`.

    - ``summary``: the dict of ``summary.json`` (docs/cli.md: steps, Newton work, energy, sensors, coupling…);
    - ``t`` (n,): the sample times, s (one per accepted step, or per ``integrator.output_interval``);
    - ``columns``: the sensor column names, in scene order (``name`` or ``name_<component>``);
    - ``values`` (n, len(columns)): the samples, in the sensors' units (m, rad, N, N·m);
    - ``series``: dict column name -> (n,) array (views of ``values``' columns);
    - ``steps``: dict of per-accepted-step arrays ``t``, ``dt`` (s), ``newton_iterations``, ``rejected``
      (int64), ``energy_total``, ``work`` (J), as ``steps.csv``;
    - ``failure``: None, or why the integration stopped early (then :func:`run` raised :class:`RunError`
      with this object as ``run``);
    - ``out``: the output folder, when one was written.
    """

    def __init__(self, raw: Dict[str, Any], out: Optional[str]) -> None:
        self.summary: Dict[str, Any] = json.loads(raw["summary"])
        self.t: np.ndarray = raw["t"]
        self.columns: List[str] = list(raw["columns"])
        self.values: np.ndarray = raw["values"]
        self.series: Dict[str, np.ndarray] = {c: self.values[:, k] for k, c in enumerate(self.columns)}
        self.steps: Dict[str, np.ndarray] = dict(raw["steps"])
        self.failure: Optional[str] = raw["failure"]
        self.out = out

    def __getitem__(self, column: str) -> np.ndarray:
        return self.series[column]

    def __repr__(self) -> str:
        return f"Run({self.summary.get('scene')!r}, {len(self.t)} samples, {self.summary.get('steps')} steps)"


def _scene_text(scene: Any) -> str:
    if isinstance(scene, (str, os.PathLike)) and not str(scene).lstrip().startswith("{"):
        with open(scene, encoding="utf-8") as f:
            return f.read()
    if isinstance(scene, str):
        return scene
    return json.dumps(scene, allow_nan=False)


def check_scene(scene: Any) -> None:
    """Parse and validate a scene (path, dict or JSON text); raises :class:`SceneError` naming the field."""
    _native.check_scene(_scene_text(scene))


def run(
    scene: Any,
    out: Optional[Union[str, os.PathLike]] = None,
    progress: Progress = False,
    *,
    cache_dir: Optional[Union[str, os.PathLike]] = None,
    service: Optional[str] = None,
    figures: bool = True,
) -> Run:
    """Run a scene (a path to a scene file, a dict, or JSON text; docs/scene-format.md).

    ``out``: also write the output folder of ``dynamics-engine run`` (CSV, summary.json, figures unless
    ``figures=False``). ``progress``: ``True`` draws the engine's progress bar on a terminal; a callable
    ``f(t, t_end)`` (s) is called at the start (``t = 0``) and after every accepted step of every coupling pass, and an exception it
    raises stops the run and propagates. ``cache_dir``: the local section cache (default ``.vamflex-cache``
    in the working directory); ``service``: analyse sections through the service at this URL instead.

    Raises :class:`SceneError` (a ``ValueError``) naming the field for a bad scene, :class:`RunError` when
    the run started and failed (with the partial :class:`Run` as ``.run`` when the integration stopped).
    The run itself holds no GIL: other Python threads keep running.
    """
    text = _scene_text(scene)
    raw = _native.run(
        text,
        None if out is None else os.fspath(out),
        progress if progress else None,
        None if cache_dir is None else os.fspath(cache_dir),
        service,
        figures,
    )
    result = Run(raw, None if out is None else os.fspath(out))
    if result.failure is not None:
        err = RunError(f"run stopped at t = {result.t[-1] if len(result.t) else 0.0}: {result.failure}", "run_failed")
        err.run = result
        raise err
    return result
