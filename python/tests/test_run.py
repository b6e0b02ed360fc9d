"""Scene runs in-process against `dynamics-engine run` on the same scene (bit for bit), the outputs'
shapes, the progress callback, and scene errors with their field paths."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import time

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


STRIP = ROOT / "scenes" / "strip-trapeze.json"  # a mesh section: the run's first act is `POST /v1/sections`

# A service that accepts connections and never answers: its own process, holding every connection open.
SILENT_SERVICE = """
import socket, sys, time
s = socket.socket()
s.bind(("127.0.0.1", 0))
s.listen(16)
print(s.getsockname()[1], flush=True)
held = []
s.settimeout(0.2)
deadline = time.monotonic() + 120
while time.monotonic() < deadline:
    try:
        held.append(s.accept()[0])
    except socket.timeout:
        pass
"""


@pytest.fixture
def silent_service():
    p = subprocess.Popen([sys.executable, "-c", SILENT_SERVICE], stdout=subprocess.PIPE, text=True)
    try:
        yield f"http://127.0.0.1:{int(p.stdout.readline())}"
    finally:
        p.kill()
        p.wait()


def run_failing(url, tmp_path, **limits):
    t0 = time.monotonic()
    with pytest.raises(vamflex.VamflexError) as err:
        vamflex.run(STRIP, service=url, cache_dir=tmp_path / "cache", **limits)
    return err.value, time.monotonic() - t0


def test_a_silent_service_fails_the_run_within_the_limits(tmp_path, silent_service):
    """Two attempts of 1 s with the documented 0.25 s wait between them (docs/cli.md): at least 2.25 s,
    and bounded by the limits, not by the 300 s default deadline."""
    err, wall = run_failing(silent_service, tmp_path, service_timeout=1, service_attempts=2,
                            service_connect_timeout=0.75)
    assert isinstance(err, vamflex.RunError)
    msg = str(err)
    assert f"POST {silent_service}/v1/sections" in msg, msg
    assert "after 2 attempts" in msg and "no complete answer within 1 s" in msg, msg
    # The limits in force are the keywords given.
    assert "connect timeout 0.75 s" in msg and "timeout per attempt 1 s" in msg, msg
    assert 2.25 - 0.05 <= wall < 2.25 * 3 + 5, wall


def test_the_deadline_cuts_the_attempts(tmp_path, silent_service):
    # 1 s, wait 0.25 s, 1 s: the next wait (0.5 s) would pass the 2.5 s deadline, so 2 of the 6 attempts.
    err, wall = run_failing(silent_service, tmp_path, service_timeout=1.0, service_deadline=2.5, service_attempts=6)
    assert isinstance(err, vamflex.RunError)
    assert f"POST {silent_service}/v1/sections" in str(err)
    assert "the deadline of 2.5 s per query was reached" in str(err), str(err)
    assert 2.2 <= wall < 2.5 * 3 + 5, wall


def test_service_limits_against_a_real_service(tmp_path, service):
    """Limits that a working service meets: the run through the service is the in-process run."""
    remote = vamflex.run(STRIP, service=service.url, service_timeout=60, service_deadline=120,
                         service_connect_timeout=5, service_attempts=1, cache_dir=tmp_path / "unused")
    local = vamflex.run(STRIP, cache_dir=tmp_path / "cache")
    assert remote.columns == local.columns and len(remote.t) > 0
    assert np.array_equal(remote.values, local.values)


@pytest.mark.parametrize(
    "keyword,value,words",
    [
        ("service_timeout", 0, "(0, 86400]"),
        ("service_timeout", -1.0, "(0, 86400]"),
        ("service_timeout", float("nan"), "(0, 86400]"),
        ("service_timeout", 1e300, "(0, 86400]"),
        ("service_connect_timeout", "soon", "number of seconds"),
        ("service_connect_timeout", True, "number of seconds"),
        ("service_deadline", float("inf"), "(0, 86400]"),
        ("service_deadline", 86400.5, "(0, 86400]"),
        ("service_attempts", 0, "[1, 100]"),
        ("service_attempts", 101, "[1, 100]"),
        ("service_attempts", 1.5, "integer"),
        ("service_attempts", 10**30, "[1, 100]"),
    ],
)
def test_bad_service_limits_name_the_keyword(tmp_path, keyword, value, words):
    with pytest.raises(vamflex.InputError) as err:
        vamflex.run(STRIP, service="http://127.0.0.1:9", cache_dir=tmp_path, **{keyword: value})
    assert err.value.field == keyword and words in err.value.message, err.value
    # Checked before anything runs: nothing was asked of the (absent) service, nothing cached.
    assert not any(tmp_path.iterdir())
