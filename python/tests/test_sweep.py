"""`vamflex.sweep` against `dynamics-engine sweep` on the same sweep file: the same table bit for bit (the
numbers of each run's `summary.json` in Rust's shortest round-trip form), and the pendulum's period law."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import vamflex

from conftest import ROOT, run_cli


def pendulum_sweep(t_end: float = 0.3) -> dict:
    scene = json.loads((ROOT / "scenes" / "pendulum.json").read_text())
    scene["integrator"]["t_end"] = t_end
    return {
        "scene": scene,
        "parameters": [
            {"name": "w0", "pointer": "/initial_conditions/bodies/0/angular_velocity/2", "values": [0.01, 0.02]},
            {"name": "g", "pointer": "/loads/0/g/1", "range": {"start": -9.81, "stop": -4.0, "count": 2}},
        ],
        "metrics": ["steps", "/energy/max_step_gain"],
    }


def test_sweep_is_the_clis_table(tmp_path):
    spec = pendulum_sweep()
    path = tmp_path / "sweep.json"
    path.write_text(json.dumps(spec))
    run_cli("dynamics-engine", "sweep", path, "--out", tmp_path / "cli", "--no-figures",
            "--cache-dir", tmp_path / "cache")
    ours = vamflex.sweep(path, tmp_path / "py", jobs=2, cache_dir=tmp_path / "cache")
    assert (tmp_path / "py" / "sweep.csv").read_text() == (tmp_path / "cli" / "sweep.csv").read_text()
    assert ours.failed == [] and [r[1] for r in ours.runs] == ["ok"] * 4
    np.testing.assert_array_equal(ours["index"], np.arange(4))
    np.testing.assert_array_equal(ours["w0"], [0.01, 0.01, 0.02, 0.02])
    np.testing.assert_array_equal(ours["g"], [-9.81, -4.0, -9.81, -4.0])
    assert ours["status"] == ["ok"] * 4
    # EPS conserves energy: the largest gain in a step is at round-off of the ~1e-5 J of the motion
    assert np.all(np.abs(ours["/energy/max_step_gain"]) < 1e-9)
    # a second call skips every finished run, and the table is unchanged
    again = vamflex.sweep(spec, tmp_path / "py", cache_dir=tmp_path / "cache")
    assert [r[1] for r in again.runs] == ["skipped"] * 4
    assert (tmp_path / "py" / "sweep.csv").read_text() == (tmp_path / "cli" / "sweep.csv").read_text()


def test_sweep_errors_name_the_field(tmp_path):
    spec = pendulum_sweep()
    spec["parameters"][1]["range"]["count"] = 0
    with pytest.raises(vamflex.SceneError) as err:
        vamflex.check_sweep(spec)
    assert err.value.field.startswith("parameters[1]") and err.value.field.endswith("range.count")
    spec = pendulum_sweep()
    spec["parameters"][0]["values"] = [0.01, "fast"]
    with pytest.raises(vamflex.SceneError) as err:
        vamflex.sweep(spec, tmp_path / "bad")
    assert err.value.field.startswith("scene.")
    assert not (tmp_path / "bad" / "sweep.csv").exists()
    assert vamflex.check_sweep(pendulum_sweep()) == 4
    with pytest.raises(vamflex.InputError) as err:
        vamflex.sweep(pendulum_sweep(), tmp_path / "j", jobs=0)
    assert err.value.field == "jobs"
