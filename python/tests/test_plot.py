"""`vamflex.plot` on the Agg backend: each helper's artists carry the data they were given (the section's
elements and their recovered values, the run's arrays, the surface's grid), and the figures write PNGs."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.image  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import PathCollection, PolyCollection  # noqa: E402

import vamflex  # noqa: E402
import vamflex.plot  # noqa: E402
from conftest import ROOT, SEED_MATERIAL, SIDE  # noqa: E402

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def png(ax, path):
    """Write the figure and read it back: a PNG of the figure's size in pixels."""
    fig = ax.figure
    fig.savefig(path, dpi=50)
    assert path.read_bytes()[:8] == PNG_MAGIC
    img = matplotlib.image.imread(path)
    w, h = fig.get_size_inches() * 50
    assert img.shape[:2] == (round(h), round(w))
    return img


def test_section_plot_has_one_patch_per_element(tmp_path):
    mesh = vamflex.mesh.rectangle(SIDE, SIDE, 6, 4, SEED_MATERIAL, kind="quad8")
    sec = vamflex.analyze(mesh)
    e = np.array([0, 0, 0, 0, 1e-3, 0])
    rec = sec.recover(strains=e)
    ax = vamflex.plot.section(sec, rec, field="stress_beam_11")
    polys = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(polys) == 1 and len(polys[0].get_paths()) == mesh.n_elements == 24
    # Each patch is its element's corners, from the mesh itself (corners first in every element).
    nodes, elements = mesh.nodes, mesh.elements
    for path, el in zip(polys[0].get_paths(), elements):
        assert np.allclose(path.vertices[:4], nodes[el[:4]], rtol=0, atol=1e-15)
    # Colours: σ11 = E x3 κ2 (pure bending about x2 of an isotropic section, ν-free in the beam frame),
    # whose mean over an element of a uniform grid is E κ2 at the element's centroid x3.
    centroid_x3 = nodes[np.array([el[:4] for el in elements])][:, :, 1].mean(axis=1)
    assert np.allclose(polys[0].get_array(), 555.55556e6 * 1e-3 * centroid_x3, rtol=1e-6, atol=1e-3)
    assert ax.get_title() == "stress_beam_11"
    assert len(ax.figure.axes) == 2  # the section and its colour bar
    png(ax, tmp_path / "section.png")


def test_section_plot_points_and_triangles(seed_section, tmp_path):
    tri = vamflex.analyze(vamflex.mesh.rectangle(SIDE, SIDE, 3, 2, SEED_MATERIAL, kind="tri6"))
    rec = tri.recover(strains=[1e-4, 0, 0, 0, 0, 0])
    ax = vamflex.plot.section(tri, rec, field="strain_material_11", points=True)
    (polys,) = [c for c in ax.collections if isinstance(c, PolyCollection)]
    assert len(polys.get_paths()) == tri.mesh_stats["elements"] == 12
    assert all(len(p.vertices) in (3, 4) for p in polys.get_paths())  # a closed triangle may repeat its start
    # Uniform axial strain: every element's mean is the strain given.
    assert np.allclose(polys.get_array(), 1e-4, rtol=1e-9)
    (dots,) = [c for c in ax.collections if isinstance(c, PathCollection)]
    assert np.array_equal(dots.get_offsets(), rec.gauss["position"])
    with pytest.raises(ValueError):
        vamflex.plot.section(seed_section, rec, field="stress_beam_99")


def test_time_series_lines_are_the_runs_arrays(tmp_path):
    r = vamflex.run(ROOT / "scenes" / "pendulum.json", cache_dir=tmp_path / "cache")
    ax = vamflex.plot.time_series(r)
    lines = ax.get_lines()
    assert [ln.get_label() for ln in lines] == r.columns
    for ln, c in zip(lines, r.columns):
        assert np.array_equal(ln.get_xdata(), r.t) and np.array_equal(ln.get_ydata(), r[c])
    one = vamflex.plot.time_series(r, columns=r.columns[:1])
    assert len(one.get_lines()) == 1 and np.array_equal(one.get_lines()[0].get_ydata(), r.values[:, 0])
    assert ax.get_xlabel() == "t (s)"
    png(ax, tmp_path / "series.png")


def test_surface_contours_span_the_data(seed_section, tmp_path):
    k1 = np.linspace(-0.03, 0.03, 9)
    g = np.linspace(0, 1e-3, 7)
    states = np.zeros((len(g), len(k1), 6))
    states[..., 0], states[..., 3] = g[:, None], k1[None, :]
    m1 = seed_section.stiffness(states.reshape(-1, 6), outputs="forces")[:, 3].reshape(len(g), len(k1))
    ax = vamflex.plot.surface(k1, g, m1, labels=("κ1 (1/m)", "γ11", "M1 (N·m)"))
    cs = next(c for c in ax.collections if hasattr(c, "levels"))  # the ContourSet
    assert len(cs.levels) >= 10
    assert cs.levels[0] <= m1.min() and cs.levels[-1] >= m1.max()
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("κ1 (1/m)", "γ11")
    assert ax.figure.axes[1].get_ylabel() == "M1 (N·m)"
    png(ax, tmp_path / "surface.png")
