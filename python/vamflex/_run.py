"""`run`: a scene through the dynamics engine, in-process."""

from __future__ import annotations

import json
import numbers
import os
from typing import Any, Callable, Dict, List, Optional, Union

import numpy as np

from . import _native
from .errors import InputError, RunError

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


def _number(value: Any, field: str, kind: type) -> Any:
    """``value`` as a ``kind`` (``float``: any real number; ``int``: an integer), ``None`` kept; a bool, a
    string or another type is an :class:`InputError` naming ``field`` (the range is checked natively)."""
    if value is None:
        return None
    ok = isinstance(value, numbers.Integral) if kind is int else isinstance(value, numbers.Real)
    if not ok or isinstance(value, (bool, np.bool_)):
        what = "an integer" if kind is int else "a number of seconds"
        raise InputError(f"expected {what}, got {value!r}", "invalid_argument", field)
    if kind is int and not -(2**63) <= value < 2**63:
        # Beyond what the extension takes; the range itself is the extension's check.
        raise InputError(f"{value} is not a number of attempts in [1, 100]", "invalid_argument", field)
    try:
        return kind(value)
    except OverflowError:
        raise InputError(f"{value} is not a number of seconds in (0, 86400]", "invalid_argument", field) from None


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
    service_connect_timeout: Optional[float] = None,
    service_timeout: Optional[float] = None,
    service_deadline: Optional[float] = None,
    service_attempts: Optional[int] = None,
) -> Run:
    """Run a scene (a path to a scene file, a dict, or JSON text; docs/scene-format.md).

    ``out``: also write the output folder of ``dynamics-engine run`` (CSV, summary.json, figures unless
    ``figures=False``). ``progress``: ``True`` draws the engine's progress bar on a terminal; a callable
    ``f(t, t_end)`` (s) is called at the start (``t = 0``) and after every accepted step of every coupling pass, and an exception it
    raises stops the run and propagates. ``cache_dir``: the local section cache (default ``.vamflex-cache``
    in the working directory); ``service``: analyse sections through the service at this URL instead.

    How long the run waits for the service, as the ``--service-*`` options of ``dynamics-engine run``
    (docs/cli.md, "Waiting for the service"; ``None`` keeps the CLI's default): ``service_connect_timeout``
    (s, 5) to connect one attempt, ``service_timeout`` (s, 120) per attempt, ``service_deadline`` (s, 300)
    per question to the service, all attempts and waits included, and ``service_attempts`` (1 to 100, 6).
    Seconds are numbers in (0, 86400]; anything else is an :class:`InputError` naming the keyword. A
    service that cannot be reached or does not answer within these limits fails the run with a
    :class:`RunError` naming the method and URL. Without ``service`` the limits are checked and unused.

    Raises :class:`SceneError` (a ``ValueError``) naming the field for a bad scene, :class:`RunError` when
    the run started and failed (with the partial :class:`Run` as ``.run`` when the integration stopped).
    The run itself holds no GIL: other Python threads keep running.
    """
    limits = {
        "service_connect_timeout": _number(service_connect_timeout, "service_connect_timeout", float),
        "service_timeout": _number(service_timeout, "service_timeout", float),
        "service_deadline": _number(service_deadline, "service_deadline", float),
        "service_attempts": _number(service_attempts, "service_attempts", int),
    }
    text = _scene_text(scene)
    raw = _native.run(
        text,
        None if out is None else os.fspath(out),
        progress if progress else None,
        None if cache_dir is None else os.fspath(cache_dir),
        service,
        figures,
        **limits,
    )
    result = Run(raw, None if out is None else os.fspath(out))
    if result.failure is not None:
        err = RunError(f"run stopped at t = {result.t[-1] if len(result.t) else 0.0}: {result.failure}", "run_failed")
        err.run = result
        raise err
    return result
