"""Scene runs in-process against `dynamics-engine run` on the same scene (bit for bit), the outputs'
shapes, the progress callback, and scene errors with their field paths."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import vamflex
from conftest import ROOT, run_cli

PENDULUM = ROOT / "scenes" / "pendulum.json"


@pytest.fixture(scope="module")
def cli_pendulum(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    run_cli("dynamics-engine", "run", PENDULUM, "--out", d / "out", "--no-figures", cwd=d)
    return d / "out"


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def test_run_is_the_clis_bit_for_bit(tmp_path, cli_pendulum):
    r = vamflex.run(PENDULUM, cache_dir=tmp_path / "cache")
    header, table = read_csv(cli_pendulum / "timeseries.csv")
    assert header == ["t", *r.columns]
    assert r.t.dtype == np.float64 and r.values.shape == (len(r.t), len(r.columns))
    assert np.array_equal(r.t, table[:, 0])
    assert np.array_equal(r.values, table[:, 1:])
    _, steps = read_csv(cli_pendulum / "steps.csv")
    assert np.array_equal(r.steps["t"], steps[:, 0]) and np.array_equal(r.steps["dt"], steps[:, 1])
    assert r.steps["newton_iterations"].dtype == np.int64
    assert np.array_equal(r.steps["newton_iterations"], steps[:, 2].astype(np.int64))
    assert np.array_equal(r.steps["energy_total"], steps[:, 4])
    cli = json.loads((cli_pendulum / "summary.json").read_text())
    for key in ("steps", "newton_iterations", "jacobians", "energy", "sensors", "scheme"):
        assert r.summary[key] == cli[key], key
    for c in r.columns:
        assert np.array_equal(r[c], r.values[:, r.columns.index(c)])


def test_run_writes_the_clis_folder(tmp_path, cli_pendulum):
    scene = json.loads(PENDULUM.read_text())
    r = vamflex.run(scene, out=tmp_path / "out", figures=False, cache_dir=tmp_path / "cache")
    assert r.out == str(tmp_path / "out")
    for name in ("timeseries.csv", "steps.csv"):
        assert (tmp_path / "out" / name).read_bytes() == (cli_pendulum / name).read_bytes(), name
    assert json.loads((tmp_path / "out" / "summary.json").read_text())["steps"] == r.summary["steps"]


def test_pendulum_period(tmp_path):
    """The scene's closed form: T = 1.63857 s for small amplitude (its description)."""
    r = vamflex.run(PENDULUM, cache_dir=tmp_path)
    name = next(c for c in r.columns if "phi" in c or "angle" in c or "rot" in c)
    x = r[name] - r[name].mean()
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    # Linear interpolation of the upward zero crossings.
    tc = r.t[up] - x[up] * (r.t[up + 1] - r.t[up]) / (x[up + 1] - x[up])
    assert np.diff(tc).mean() == pytest.approx(1.63857, rel=2e-3)


def test_progress_callback(tmp_path):
    seen = []
    r = vamflex.run(PENDULUM, progress=lambda t, t_end: seen.append((t, t_end)), cache_dir=tmp_path)
    # Once at the start, then after every accepted step.
    assert len(seen) == r.summary["steps"] + 1
    ts = np.array([t for t, _ in seen])
    assert ts[0] == 0.0 and np.all(np.diff(ts) > 0) and ts[-1] == pytest.approx(seen[0][1])
    assert np.array_equal(ts, r.t)


def test_progress_callback_can_stop_the_run(tmp_path):
    class Enough(Exception):
        pass

    def stop(t, t_end):
        if t > 0.1:
            raise Enough(t)

    with pytest.raises(Enough):
        vamflex.run(PENDULUM, progress=stop, cache_dir=tmp_path)


def test_scene_errors_name_the_field(tmp_path):
    scene = json.loads(PENDULUM.read_text())
    scene["joints"][0]["bodies"] = ["ground", "rod2"]
    with pytest.raises(vamflex.SceneError) as err:
        vamflex.run(scene, cache_dir=tmp_path)
    assert isinstance(err.value, ValueError)
    assert err.value.field == "joints[0].bodies"
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(scene))
    cli = run_cli("dynamics-engine", "check", bad, check=False)
    assert cli.returncode == 2 and "joints[0].bodies" in cli.stderr
    scene = json.loads(PENDULUM.read_text())
    scene["integrator"]["scheme"] = "rk4"
    with pytest.raises(vamflex.SceneError) as err:
        vamflex.check_scene(scene)
    assert err.value.field.startswith("integrator")
