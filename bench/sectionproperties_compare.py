"""Time `sectionproperties` (Python, Tri6 warping FE) on the seed's bar-1 square and compare with vamflex.

Section: a = 0.26833 m square, E = 555.55556e6 Pa, nu = -0.28 (seed Tables 1-2), as in
`section-service bench`. For a ladder of meshes (max triangle area a^2/n) it times
`calculate_geometric_properties() + calculate_warping_properties()` (the counterpart of vamflex's full
linear analysis; meshing is timed separately) and reports the errors of
  GJ  vs G*J, J from the Saint-Venant series (seed eq. (18), the same reference as the Rust bench), and
  k2 = A_s2/A (energy-consistent shear factor, sectionproperties computes it with nu) vs the reference
     given by --k-ref, or read from the vamflex bench output (--ours), or the docs/theory/section-analysis.md table.
With --ours (the markdown output of `section-service bench`), it also prints, for each vamflex mesh, the
fastest sectionproperties run whose |GJ error| (and |k2 error|) is at most vamflex's, and the time ratio.
"""
import argparse
import math
import re
import statistics
import sys
import time

A = 0.26833
E = 555.55556e6
RHO = 44.44444
K_TABLE = {0.0: 0.833333, 0.2: 0.830656, 0.25: 0.82948, 0.3: 0.828216, 0.33: 0.827423}


def saint_venant_j(a, b):
    """Seed eq. (18): J = b a^3/3 - (64 a^4/pi^5) sum tanh((2n+1) pi b/(2a))/(2n+1)^5, a <= b."""
    a, b = min(a, b), max(a, b)
    s = 0.0
    for n in range(100000):
        m = 2 * n + 1
        t = math.tanh(m * math.pi * b / (2 * a)) / m**5
        s += t
        if t < 1e-18 * s:
            break
    return b * a**3 / 3 - 64 * a**4 / math.pi**5 * s


def parse_ours(path):
    """Rows (elements, median_ms, gj_err, k_err) and the k2 reference from `section-service bench` output."""
    rows, k_ref = [], None
    with open(path) as f:
        for line in f:
            m = re.search(r"Richardson extrapolation ([0-9.eE+-]+)", line) or re.search(
                r"converged value ([0-9.eE+-]+)", line
            )
            if m and k_ref is None:
                k_ref = float(m.group(1))
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if len(cells) in (10, 11) and re.match(r"^\d+x\d+$", cells[0]):
                k_err = None if cells[9] == "n/a" else float(cells[9])
                rows.append((int(cells[1]), float(cells[5]), float(cells[7]), k_err))
    return rows, k_ref


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--nu", type=float, default=-0.28)
    ap.add_argument("--k-ref", type=float, default=None)
    ap.add_argument("--ours", default=None)
    ap.add_argument("--max-elements", type=int, default=40000)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--save", default=None, help="write the sectionproperties rows as JSON")
    ap.add_argument("--load", default=None, help="reuse rows saved by --save instead of re-running")
    args = ap.parse_args()

    from sectionproperties.analysis.section import Section
    from sectionproperties.pre.library import rectangular_section
    from sectionproperties.pre.pre import Material

    ours, k_from_ours = parse_ours(args.ours) if args.ours else ([], None)
    k_ref = args.k_ref or k_from_ours or K_TABLE.get(args.nu)
    g = E / (2 * (1 + args.nu))
    gj_ref = g * saint_venant_j(A, A)
    area = A * A
    mat = Material(
        name="bar", elastic_modulus=E, poissons_ratio=args.nu, yield_strength=1.0, density=RHO, color="grey"
    )
    print(f"sectionproperties on the seed square, nu = {args.nu}; GJ ref {gj_ref:.6e} (Saint-Venant series), k2 ref {k_ref}")
    print()
    print("| max area | elements (tri6) | mesh time (ms) | analysis time, median (ms) | runs | GJ rel. error | k2 | k2 rel. error |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")

    def errors(gj, k2):
        return (gj - gj_ref) / gj_ref, ((k2 - k_ref) / k_ref if k_ref else float("nan"))

    # Rows: (elements, median analysis time s, GJ, k2); errors are formed against the references above.
    results = []
    if args.load:
        import json

        with open(args.load) as f:
            results = [tuple(r) for r in json.load(f)]
        for n_el, t, gj, k2 in results:
            gj_err, k_err = errors(gj, k2)
            print(f"| (saved) | {n_el} | | {t * 1e3:.1f} | | {gj_err:+.2e} | {k2:.7f} | {k_err:+.2e} |")
    n = 25
    while not args.load:
        max_area = area / n
        geom = rectangular_section(d=A, b=A, material=mat)
        t0 = time.perf_counter()
        geom = geom.create_mesh(mesh_sizes=[max_area])
        t_mesh = time.perf_counter() - t0
        sec = Section(geom)
        n_el = len(sec.elements)
        if n_el > args.max_elements:
            break
        runs = args.runs if n_el <= 10000 else 1
        times = []
        for _ in range(runs):
            sec = Section(geom)
            t0 = time.perf_counter()
            sec.calculate_geometric_properties()
            sec.calculate_warping_properties()
            times.append(time.perf_counter() - t0)
        gj = sec.get_ej() / (2 * (1 + args.nu))
        eas2, _eas3 = sec.get_eas()
        k2 = eas2 / (E * area)
        t = statistics.median(times)
        results.append((n_el, t, gj, k2))
        gj_err, k_err = errors(gj, k2)
        print(
            f"| a²/{n} | {n_el} | {t_mesh * 1e3:.1f} | {t * 1e3:.1f} | {runs} | {gj_err:+.2e} | {k2:.7f} | {k_err:+.2e} |",
            flush=True,
        )
        n *= 2
    if args.save:
        import json

        with open(args.save, "w") as f:
            json.dump(results, f)

    if ours:
        print()
        print("Time at matched error (fastest sectionproperties run at least as accurate as vamflex's mesh):")
        print()
        print("| vamflex elements | vamflex time (ms) | vamflex GJ err | vamflex k2 err | SP elements | SP time (ms) | SP GJ err | SP k2 err | speed-up | SP time interpolated at vamflex's GJ err (ms) | speed-up (interpolated) |")
        print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")

        def interpolated_time(target):
            """SP time at |GJ err| = target: log-log interpolation between the bracketing SP runs."""
            pts = sorted((abs(errors(r[2], r[3])[0]), r[1]) for r in results)
            for (e_lo, t_lo), (e_hi, t_hi) in zip(pts, pts[1:]):
                if e_lo <= target <= e_hi and e_lo > 0:
                    w = math.log(target / e_lo) / math.log(e_hi / e_lo)
                    return math.exp(math.log(t_lo) + w * (math.log(t_hi) - math.log(t_lo)))
            return None
        # The k2 reference read from vamflex's bench output (sectionproperties' converged 0.8189632) has 7
        # significant digits and is uncertain in the last one (the saved sectionproperties runs give
        # 0.81896325 on their finest meshes, 6.5e-8 from it): k2 errors below 1.5e-7 cannot be told apart,
        # so both sides' k2 errors are floored there before they are compared. A reference given with
        # --k-ref or taken from the table is used as exact (no floor).
        k_res = 1.5e-7 if (k_from_ours and not args.k_ref) else 0.0
        for el, ms, gj_err, k_err in ours:
            ok = []
            for r in results:
                e_gj, e_k = errors(r[2], r[3])
                k_fine = k_err is None or math.isnan(e_k) or max(abs(e_k), k_res) <= max(abs(k_err), k_res)
                if abs(e_gj) <= abs(gj_err) and k_fine:
                    ok.append((r, e_gj, e_k))
            k_txt = "n/a" if k_err is None else f"{k_err:+.2e}"
            ti = interpolated_time(abs(gj_err))
            ti_txt = ("", "") if ti is None else (f"{ti * 1e3:.1f}", f"{ti * 1e3 / ms:.0f}x")
            if not ok:
                print(f"| {el} | {ms:.3f} | {gj_err:+.2e} | {k_txt} | none up to {results[-1][0] if results else 0} elements | | | | | {ti_txt[0]} | {ti_txt[1]} |")
                continue
            (r, e_gj, e_k) = min(ok, key=lambda x: x[0][1])
            print(
                f"| {el} | {ms:.3f} | {gj_err:+.2e} | {k_txt} | {r[0]} | {r[1] * 1e3:.1f} | {e_gj:+.2e} | {e_k:+.2e} | {r[1] * 1e3 / ms:.0f}x | {ti_txt[0]} | {ti_txt[1]} |"
            )


if __name__ == "__main__":
    sys.exit(main())
