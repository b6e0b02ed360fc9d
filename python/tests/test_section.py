"""In-process sections against the CLI's JSON for the same input (bit for bit: same library code path),
shapes and dtypes, closed forms the code did not produce, and the errors with their field paths."""

from __future__ import annotations

import json
import sys
import threading
import time

import numpy as np
import pytest

import vamflex
from conftest import SEED_MATERIAL, SIDE, run_cli

MATRICES = {"timoshenko_stiffness": (6, 6), "classical_stiffness": (4, 4), "mass_matrix": (6, 6)}
CENTRES = ("mass_center", "tension_center", "shear_center")
SCALARS = ("mass_per_length", "area", "principal_bending_angle_deg")


def seed_states(n: int) -> np.ndarray:
    """Strain states of the seed's bar-1 magnitudes (those of the Rust law bench)."""
    x = np.arange(n) * 0.618
    return np.stack(
        [1e-4 * np.sin(x), 1e-4 * np.cos(2 * x), 1e-4 * np.sin(3 * x), 0.03 * np.cos(x), 0.07 * np.sin(0.5 * x),
         0.005 * np.sin(x)],
        axis=1,
    )


def test_generator_makes_the_clis_mesh(seed_mesh_file):
    ours = vamflex.mesh.rectangle(SIDE, SIDE, 10, 10, SEED_MATERIAL, kind="quad8")
    assert json.loads(ours.to_json()) == json.loads(seed_mesh_file.read_text())
    assert (ours.n_nodes, ours.n_elements) == (21 * 21 - 100, 100)
    assert ours.nodes.shape == (341, 2) and ours.nodes.dtype == np.float64


def test_properties_are_the_clis_bit_for_bit(seed_section, cli_analysis):
    props = cli_analysis["properties"]
    for name, shape in MATRICES.items():
        a = getattr(seed_section, name)
        assert a.shape == shape and a.dtype == np.float64
        # array_equal on float64: every bit of every entry (no NaNs here).
        assert np.array_equal(a, np.array(props[name])), name
    for name in CENTRES:
        a = getattr(seed_section, name)
        assert a.shape == (2,) and np.array_equal(a, np.array(props[name])), name
    for name in SCALARS:
        assert getattr(seed_section, name) == props[name], name
    assert seed_section.mesh_stats == props["mesh_stats"]
    assert seed_section.id == cli_analysis["section_id"]
    assert len(seed_section.id) == 64


def test_closed_forms_of_the_square(seed_section):
    a, E, nu, rho = SIDE, 555.55556e6, -0.28, 44.44444
    G = E / (2 * (1 + nu))
    k6 = seed_section.timoshenko_stiffness
    assert seed_section.area == pytest.approx(a * a, rel=1e-12)
    assert seed_section.mass_per_length == pytest.approx(rho * a * a, rel=1e-12)
    assert k6[0, 0] == pytest.approx(E * a * a, rel=1e-9)
    assert k6[4, 4] == pytest.approx(E * a**4 / 12, rel=1e-9)
    # Saint-Venant torsion of a square: J = 0.140577 a^4 (series); the 10x10 Q8 mesh is within 1e-3.
    assert k6[3, 3] == pytest.approx(0.1405770 * G * a**4, rel=1e-3)
    assert np.allclose(seed_section.shear_center, 0, atol=1e-12)


def test_mesh_sources_give_the_same_section(seed_mesh_file, seed_section):
    text = seed_mesh_file.read_text()
    for source in (text, json.loads(text), vamflex.Mesh(text), seed_mesh_file, str(seed_mesh_file)):
        s = vamflex.analyze(source)
        assert s.id == seed_section.id
        assert np.array_equal(s.timoshenko_stiffness, seed_section.timoshenko_stiffness)


@pytest.mark.parametrize("model", ["trapeze", "linear"])
def test_stiffness_is_the_clis_bit_for_bit(tmp_path, seed_mesh_file, seed_section, model):
    e = seed_states(25)
    (tmp_path / "s.json").write_text(json.dumps(e.tolist()))
    cli = json.loads(
        run_cli("section-service", "stiffness", seed_mesh_file, "--strains", tmp_path / "s.json", "--model", model,
                "--compact").stdout
    )["results"]
    f, k, s = seed_section.stiffness(e, model=model)
    assert f.shape == (25, 6) and k.shape == (25, 6, 6) and s.shape == (25, 6, 6)
    assert f.dtype == k.dtype == s.dtype == np.float64
    assert np.array_equal(f, np.array([r["forces"] for r in cli]))
    assert np.array_equal(k, np.array([r["tangent"] for r in cli]))
    assert np.array_equal(s, np.array([r["secant"] for r in cli]))


def test_exact_is_the_clis_to_round_off(tmp_path, seed_mesh_file, seed_section):
    """`exact` solves run faer's parallel kernels, whose summation order follows the thread split: the same
    states agree to round-off of the largest force, not bit for bit."""
    e = seed_states(2)
    (tmp_path / "s.json").write_text(json.dumps(e.tolist()))
    cli = json.loads(
        run_cli("section-service", "stiffness", seed_mesh_file, "--strains", tmp_path / "s.json", "--model", "exact",
                "--outputs", "forces,tangent", "--compact").stdout
    )["results"]
    f, k = seed_section.stiffness(e, model="exact", outputs=("forces", "tangent"))
    f_cli, k_cli = np.array([r["forces"] for r in cli]), np.array([r["tangent"] for r in cli])
    assert np.allclose(f, f_cli, rtol=1e-10, atol=1e-12 * np.abs(f_cli).max())
    assert np.allclose(k, k_cli, rtol=1e-10, atol=1e-12 * np.abs(k_cli).max())
    # Not the trapeze numbers: the nonlinear solve is a different law.
    assert not np.allclose(f, seed_section.stiffness(e, outputs="forces"), rtol=1e-9)


def test_stiffness_identities(seed_section):
    e = seed_states(50)
    f_lin = seed_section.stiffness(e, model="linear", outputs="forces")
    assert np.allclose(f_lin, e @ seed_section.timoshenko_stiffness.T, rtol=1e-14, atol=0)
    f, s = seed_section.stiffness(e, outputs=("forces", "secant"))
    # S_NL(e) e = f(e), and the trapeze forces differ from the linear ones (the trapeze effect).
    assert np.allclose(np.einsum("nij,nj->ni", s, e), f, rtol=1e-10, atol=1e-9 * np.abs(f).max())
    assert not np.allclose(f, f_lin, rtol=1e-6)
    # At zero strain the tangent is K6.
    k0 = seed_section.stiffness(np.zeros(6), outputs="tangent")
    assert k0.shape == (6, 6) and np.allclose(k0, seed_section.timoshenko_stiffness, rtol=1e-12)


def test_stiffness_outputs_order_and_input_forms(seed_section):
    e = seed_states(10)
    f, k, s = seed_section.stiffness(e)
    s2, f2 = seed_section.stiffness(e, outputs=["secant", "forces"])
    assert np.array_equal(s2, s) and np.array_equal(f2, f)
    # Lists, Fortran-ordered and float32-exact arrays are converted once; the numbers do not change.
    assert np.array_equal(seed_section.stiffness(e.tolist(), outputs="forces"), f)
    assert np.array_equal(seed_section.stiffness(np.asfortranarray(e), outputs="forces"), f)
    one = seed_section.stiffness(e[3], outputs=("forces", "tangent"))
    assert one[0].shape == (6,) and one[1].shape == (6, 6)
    assert np.array_equal(one[0], f[3]) and np.array_equal(one[1], k[3])
    empty = seed_section.stiffness(np.zeros((0, 6)), outputs="forces")
    assert empty.shape == (0, 6)


def test_parallel_batches_equal_one_at_a_time(seed_section):
    e = seed_states(9000)  # more than two chunks of 4096
    f = seed_section.stiffness(e, outputs="forces")
    for i in (0, 4095, 4096, 8191, 8999):
        assert np.array_equal(seed_section.stiffness(e[i], outputs="forces"), f[i])


def test_stiffness_releases_the_gil(seed_section):
    """A thread that counts gets the interpreter while the batch runs. The switch interval is raised to
    1 s, so a call that kept the GIL would not be interrupted for the counter during its run (0.02–0.5 s)."""
    e = seed_states(200_000)
    count = 0
    stop = threading.Event()

    def spin():
        nonlocal count
        while not stop.is_set():
            count += 1
            if count % 100 == 0:
                time.sleep(0)  # lets the main thread back in once the call returns

    old = sys.getswitchinterval()
    sys.setswitchinterval(1.0)
    try:
        t = threading.Thread(target=spin)
        t.start()
        time.sleep(0.01)
        before = count
        seed_section.stiffness(e, outputs=("forces", "tangent"))
        during = count - before
        stop.set()
        t.join()
    finally:
        sys.setswitchinterval(old)
    assert during > 1000, during


def test_law_data(seed_section):
    law = seed_section.law()
    assert law["section_id"] == seed_section.id
    assert law["solver_version"] == vamflex.SOLVER_VERSION
    assert law["local_models"] == ["linear", "trapeze"]
    t = law["trapeze"]
    assert t["k6"].shape == (6, 6) and t["s_hat"].shape == (11, 11) and t["d_t"].shape == (6, 6, 6)
    assert t["h_nl"].shape == (6, 6)
    assert np.array_equal(t["k6"], seed_section.timoshenko_stiffness)
    assert np.array_equal(law["classical_stiffness"], seed_section.classical_stiffness)
    # The radius is the farthest node: the square's corner.
    assert t["radius"] == pytest.approx(SIDE / np.sqrt(2), rel=1e-12)
    assert np.allclose(t["d_t"], np.transpose(t["d_t"], (1, 0, 2)), rtol=0, atol=0)


def test_recovery(seed_section):
    e = seed_states(4)[3]
    r = seed_section.recover(strains=e)
    m = 100 * 9  # 3x3 Gauss points per Q8
    g = r.gauss
    assert g["position"].shape == (m, 2) and g["weight"].shape == (m,) and g["element"].dtype == np.int64
    for name in ("strain_beam", "stress_beam", "strain_material", "stress_material"):
        assert g[name].shape == (m, 6) and g[name].dtype == np.float64
    assert r.nodes["node"].shape == (800,)
    assert np.array_equal(r.strains, e)
    assert np.allclose(r.forces, seed_section.timoshenko_stiffness @ e, rtol=1e-14)
    assert g["weight"].sum() == pytest.approx(SIDE * SIDE, rel=1e-12)
    scale = np.abs(r.forces).max()
    assert np.allclose(r.resultants(), r.forces, rtol=1e-8, atol=1e-8 * scale)
    # From forces: the same state back.
    back = seed_section.recover(forces=r.forces)
    assert np.allclose(back.strains, e, rtol=1e-9, atol=1e-15)


def test_exact_recovery_integrates_to_the_exact_law(seed_section):
    # The exact field's resultants F = ∫t, M = ∫ y × t against the `exact` law's own forces at the state
    # (computed by `stiffness`, not by the recovery): forces to 1e-9 of the largest, moments to 1e-3 (the
    # Timoshenko correction the law adds is linear, so its moment about the warped position differs at
    # second order; docs/theory/recovery.md §4).
    e = seed_states(4)[3]
    r = seed_section.recover(strains=e, model="exact")
    assert r.model == "exact" and r.gauss["traction"].shape == (900, 3) and r.gauss["warping"].shape == (900, 3)
    f = np.asarray(seed_section.stiffness(e, model="exact", outputs="forces")).reshape(6)
    assert np.allclose(r.forces, f, rtol=1e-12, atol=1e-12 * np.abs(f).max())
    res = r.resultants()
    assert np.allclose(res[:3], f[:3], rtol=0, atol=1e-9 * np.abs(f[:3]).max())
    assert np.allclose(res[3:], f[3:], rtol=0, atol=1e-3 * np.abs(f[3:]).max())


def test_trapeze_recovery_integrates_to_the_trapeze_law(seed_section):
    # The trapeze field's resultants (∫t, ∫x × t, plus the cubic correction it reports) against the trapeze
    # law's own forces at the state (computed by `stiffness`, not by the recovery): to round-off, 1e-9 of the
    # largest force and moment (docs/theory/recovery.md §5).
    e = seed_states(4)[3]
    r = seed_section.recover(strains=e, model="trapeze")
    assert r.model == "trapeze" and r.gauss["traction"].shape == (900, 3) and "warping" not in r.gauss
    assert r.correction_forces is not None and r.correction_forces.shape == (6,)
    f = np.asarray(seed_section.stiffness(e, model="trapeze", outputs="forces")).reshape(6)
    assert np.allclose(r.forces, f, rtol=1e-12, atol=1e-12 * np.abs(f).max())
    res = r.resultants()
    assert np.allclose(res[:3], f[:3], rtol=0, atol=1e-9 * np.abs(f[:3]).max())
    assert np.allclose(res[3:], f[3:], rtol=0, atol=1e-9 * np.abs(f[3:]).max())
    # a state beyond the laws' range is an error naming the component, not a field
    with pytest.raises(vamflex.VamflexError) as err:
        seed_section.recover(strains=[0, 0, 0, 1e3, 0, 0], model="trapeze")
    assert (err.value.field, err.value.code) == ("strains[3]", "strain_out_of_range")


def test_bad_mesh_names_the_field_as_the_cli(tmp_path, seed_mesh_file):
    mesh = json.loads(seed_mesh_file.read_text())
    mesh["elements"][7]["nodes"][2] = 10_000
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(mesh))
    cli = run_cli("section-service", "analyze", path, check=False)
    assert cli.returncode == 2
    with pytest.raises(vamflex.MeshError) as err:
        vamflex.analyze(mesh)
    assert isinstance(err.value, ValueError) and isinstance(err.value, vamflex.VamflexError)
    assert err.value.field == "elements[7].nodes[2]"
    assert err.value.code == "node_index_out_of_range"
    assert err.value.field in cli.stderr and err.value.code in cli.stderr


def test_mesh_shape_errors_name_the_path():
    with pytest.raises(vamflex.MeshError) as err:
        vamflex.Mesh({"nodes": [[0, 0], [1, 0], [1, 1]], "elements": [{"nodes": [0, 1, "x"], "material": "m"}],
                      "materials": {}})
    assert err.value.field == "elements[0].nodes[2]"
    with pytest.raises(vamflex.MeshError) as err:
        vamflex.Mesh('{"nodes": [[0, 0]], "elements": [], "materials": {"m": {"kind": "isotropic", "E": 1}}}')
    assert err.value.field == "materials.m"
    with pytest.raises(vamflex.MeshError) as err:
        vamflex.mesh.rectangle(1, 1, 2, 2, SEED_MATERIAL, kind="quad7")
    assert err.value.field == "kind"
    with pytest.raises(vamflex.MeshError) as err:
        vamflex.mesh.rectangle(1, 1, 2, 2, SEED_MATERIAL, grading=2.0)
    assert err.value.code == "invalid_parameter"


def test_strain_errors_name_the_state(seed_section):
    e = seed_states(6)
    e[4, 4] = 50.0  # κ2 = 50 1/m: a fibre strain of 9.5 at the corner
    with pytest.raises(vamflex.StrainError) as err:
        seed_section.stiffness(e)
    assert (err.value.field, err.value.code) == ("strains[4][4]", "strain_out_of_range")
    e[4, 4] = 0.0
    e[2, 1] = np.nan
    with pytest.raises(vamflex.StrainError) as err:
        seed_section.stiffness(e)
    assert (err.value.field, err.value.code) == ("strains[2][1]", "not_finite")
    with pytest.raises(vamflex.StrainError) as err:
        seed_section.stiffness(np.zeros((3, 5)))
    assert (err.value.field, err.value.code) == ("strains", "wrong_length")
    with pytest.raises(vamflex.InputError) as err:
        seed_section.stiffness(np.zeros(6), model="cubic")
    assert err.value.field == "model"
    with pytest.raises(ValueError) as err:
        seed_section.stiffness(np.zeros(6), outputs=("forces", "energy"))
    assert err.value.field == "outputs[1]"
    with pytest.raises(vamflex.StrainError) as err:
        seed_section.recover(strains=[0, 0, 0, np.inf, 0, 0])
    assert (err.value.field, err.value.code) == ("strains[3]", "not_finite")
    with pytest.raises(vamflex.StrainError) as err:
        seed_section.recover(strains=np.zeros(6), forces=np.zeros(6))
    assert err.value.code == "strains_or_forces"


def test_unknown_options_are_rejected(seed_mesh_file):
    with pytest.raises(vamflex.InputError) as err:
        vamflex.analyze(seed_mesh_file, refine=2)
    assert err.value.field.startswith("options")


@pytest.mark.parametrize("model", ["trapeze", "linear"])
def test_out_arrays_are_written_in_place(seed_section, model):
    e = seed_states(5000)  # two chunks: both are written into the caller's arrays
    f, k, s = seed_section.stiffness(e, model=model)
    out = (np.full((5000, 6), np.nan), np.full((5000, 6, 6), np.nan), np.full((5000, 6, 6), np.nan))
    got = seed_section.stiffness(e, model=model, out=out)
    assert all(g is o for g, o in zip(got, out))
    assert np.array_equal(out[0], f) and np.array_equal(out[1], k) and np.array_equal(out[2], s)
    # Reused for other states, in another order of outputs, and for one output alone.
    e2 = e[::-1].copy()
    k2, f2 = seed_section.stiffness(e2, model=model, outputs=("tangent", "forces"), out=(out[1], out[0]))
    assert k2 is out[1] and np.array_equal(k2, k[::-1]) and np.array_equal(f2, f[::-1])
    only = seed_section.stiffness(e, model=model, outputs="secant", out=out[2])
    assert only is out[2] and np.array_equal(only, s)


def test_out_arrays_of_one_state_and_of_exact(seed_section):
    e = seed_states(3)
    f1, k1 = np.empty(6), np.empty((6, 6))
    got = seed_section.stiffness(e[2], outputs=("forces", "tangent"), out=(f1, k1))
    assert got[0] is f1 and got[1] is k1
    f, k = seed_section.stiffness(e, outputs=("forces", "tangent"))
    assert np.array_equal(f1, f[2]) and np.array_equal(k1, k[2])
    fx = np.full((1, 6), np.nan)
    seed_section.stiffness(e[:1], model="exact", outputs="forces", out=fx)
    assert np.array_equal(fx, seed_section.stiffness(e[:1], model="exact", outputs="forces"))


def test_new_output_arrays_are_never_shared_and_fully_written(seed_section):
    """New result arrays sit on memory recycled from freed results (docs/python.md): a live result is never
    handed out again, and every entry of a recycled buffer is rewritten (the reference: the same call into
    NaN-filled `out=` arrays)."""
    e, e2 = seed_states(5000), seed_states(5000)[::-1] * 0.5
    ref = (np.full((5000, 6), np.nan), np.full((5000, 6, 6), np.nan), np.full((5000, 6, 6), np.nan))
    seed_section.stiffness(e2, out=ref)
    first = seed_section.stiffness(e)
    kept = tuple(a.copy() for a in first)
    for a in first:
        assert a.flags.c_contiguous and a.flags.writeable and a.dtype == np.float64
    second = seed_section.stiffness(e2)
    for a, b in zip(first, second):
        assert not np.shares_memory(a, b)
    assert all(np.array_equal(a, k) for a, k in zip(first, kept))
    assert all(np.array_equal(a, r) for a, r in zip(second, ref))
    ref_lin = seed_section.stiffness(e2, model="linear", outputs="forces", out=np.full((5000, 6), np.nan))
    del first, second
    for _ in range(3):  # buffers of the freed results come back: still every entry written
        again = seed_section.stiffness(e2)
        assert all(np.array_equal(a, r) for a, r in zip(again, ref))
        forces = seed_section.stiffness(e2, model="linear", outputs="forces")
        assert np.array_equal(forces, ref_lin)
        del again, forces
    # A result outlives its section and can be written by the caller.
    f = vamflex.analyze(vamflex.mesh.rectangle(SIDE, SIDE, 2, 2, SEED_MATERIAL)).stiffness(e, outputs="forces")
    f[:] = 1.0
    assert np.all(f == 1.0)


def test_bad_out_arrays_name_the_field(seed_section):
    e = seed_states(4)
    good = (np.empty((4, 6)), np.empty((4, 6, 6)), np.empty((4, 6, 6)))
    read_only = np.empty((4, 6, 6))
    read_only.flags.writeable = False
    cases = [
        ((good[0], good[1]), "out", "expected 3 arrays"),
        (good[0], "out", "sequence"),
        ((good[0], good[1].astype(np.float32), good[2]), "out[1]", "float64"),
        ((good[0], np.empty((4, 36)), good[2]), "out[1]", "shape"),
        ((good[0], good[1], np.empty((6, 6, 4)).transpose(2, 0, 1)), "out[2]", "C-contiguous"),
        ((good[0], good[1], read_only), "out[2]", "read-only"),
        ((good[0].tolist(), good[1], good[2]), "out[0]", "numpy array"),
        ((good[0], good[1], good[1]), "out[2]", "another output"),
        ((e, good[1], good[2]), "out[0]", "strains"),
    ]
    for out, field, words in cases:
        with pytest.raises(vamflex.InputError) as err:
            seed_section.stiffness(e, out=out)
        assert err.value.field == field and words in err.value.message, (field, err.value)
    with pytest.raises(vamflex.InputError) as err:
        seed_section.stiffness(e, outputs="forces", out=np.empty((5, 6)))
    assert err.value.field == "out"
    # The extension checks the same on its own (shape, overlap) when called directly.
    with pytest.raises(vamflex.InputError) as err:
        seed_section._backend.stiffness(e, "trapeze", ["forces"], out_forces=np.empty((3, 6)))
    assert err.value.field == "out.forces"
    with pytest.raises(vamflex.InputError) as err:
        seed_section._backend.stiffness(e, "trapeze", ["forces"], out_forces=e)
    assert err.value.field == "out.forces"


def test_out_arrays_keep_their_contents_on_a_bad_state(seed_section):
    e = seed_states(6000)
    e[5500, 4] = np.inf
    out = (np.zeros((6000, 6)), np.zeros((6000, 6, 6)), np.zeros((6000, 6, 6)))
    with pytest.raises(vamflex.StrainError) as err:
        seed_section.stiffness(e, out=out)
    assert err.value.field == "strains[5500][4]"
    assert not any(a.any() for a in out)


@pytest.mark.parametrize("outputs", ["forces", ("forces", "tangent", "secant")])
@pytest.mark.parametrize("model", ["linear", "trapeze"])
def test_the_first_bad_state_is_named_across_parallel_chunks(seed_section, model, outputs):
    # New output arrays check each state as it is evaluated, chunk by chunk in parallel; the error must
    # still name the lowest bad index, as the check-everything-first path of `out=` does.
    e = seed_states(20000)
    e[17000, 3] = np.inf
    e[9001, 5] = 50.0
    e[9001, 0] = np.nan
    with pytest.raises(vamflex.StrainError) as err:
        seed_section.stiffness(e, model=model, outputs=outputs)
    assert (err.value.field, err.value.code) == ("strains[9001][0]", "not_finite")
    out = np.full((20000, 6), 7.0)
    with pytest.raises(vamflex.StrainError) as err2:
        seed_section.stiffness(e, model=model, outputs="forces", out=out)
    assert err2.value.field == err.value.field and (out == 7.0).all()
