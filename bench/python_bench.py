"""Speed of the Python package against the Rust library on the seed's bar-1 square (10x10 Q8).

- `section.stiffness` on 10^5 trapeze states (the strain magnitudes of
  `section-service/examples/nonlinear_bench.rs`), all three outputs (new arrays, and arrays given with `out=`)
  and forces alone, in one call and as 100 calls of 1000 states: time per state;
- `vamflex.analyze` of the seed mesh (a `vamflex.Mesh` built once): wall time per analysis.

Prints one JSON line per measurement (median and range over --runs repetitions). Compare with
`cargo run --release -p section-service --example nonlinear_bench` (trapeze per-state cost) and
`section-service bench --sizes 10 --runs 101` (in-process analysis), interleaved (bench/python_bench.sh).

Run: python bench/python_bench.py [--runs N] [--what stiffness|analyze|all]
"""

import argparse
import json
import time

import numpy as np

import vamflex


def states(n):
    x = (np.arange(n) % 1024) * 0.618
    return np.stack(
        [1e-4 * np.sin(x), 1e-4 * np.cos(2 * x), 1e-4 * np.sin(3 * x), 0.03 * np.cos(x), 0.07 * np.sin(0.5 * x),
         0.005 * np.sin(x)],
        axis=1,
    )


def stats(name, samples, per=1):
    s = np.array(samples) / per
    return {"what": name, "median": float(np.median(s)), "min": float(s.min()), "max": float(s.max()), "runs": len(s)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=21)
    ap.add_argument("--what", default="all")
    a = ap.parse_args()
    mesh = vamflex.mesh.rectangle(0.26833, 0.26833, 10, 10, vamflex.mesh.isotropic(555.55556e6, -0.28, 44.44444))
    section = vamflex.analyze(mesh)
    if a.what in ("all", "stiffness"):
        n = 100_000
        e = states(n)
        section.stiffness(e[:10])  # the law is built on first use
        for outputs, label in ((("forces", "tangent", "secant"), "trapeze all outputs, ns/state"),
                               ("forces", "trapeze forces, ns/state")):
            t = []
            for _ in range(a.runs):
                t0 = time.perf_counter()
                section.stiffness(e, model="trapeze", outputs=outputs)
                t.append((time.perf_counter() - t0) * 1e9)
            print(json.dumps(stats(label, t, n)))
        # The same call writing into arrays allocated once (`out=`): no fresh memory per call.
        out = (np.empty((n, 6)), np.empty((n, 6, 6)), np.empty((n, 6, 6)))
        t = []
        for _ in range(a.runs):
            t0 = time.perf_counter()
            section.stiffness(e, model="trapeze", out=out)
            t.append((time.perf_counter() - t0) * 1e9)
        print(json.dumps(stats("trapeze all outputs into out=, ns/state", t, n)))
        # Forces alone, new arrays (each state checked as it is evaluated, one pass) and into `out=` (every
        # state checked before the first is evaluated, so the array survives an error), alternated.
        fout = np.empty((n, 6))
        t_new, t_out = [], []
        for _ in range(a.runs):
            t0 = time.perf_counter()
            section.stiffness(e, model="trapeze", outputs="forces")
            t_new.append((time.perf_counter() - t0) * 1e9)
            t0 = time.perf_counter()
            section.stiffness(e, model="trapeze", outputs="forces", out=fout)
            t_out.append((time.perf_counter() - t0) * 1e9)
        print(json.dumps(stats("trapeze forces (alternated), new arrays, ns/state", t_new, n)))
        print(json.dumps(stats("trapeze forces (alternated), into out=, ns/state", t_out, n)))
        # 10^5 states as 100 calls of 1000, each call's results dropped before the next.
        small = e[:1000].copy()
        for outputs, label in ((("forces", "tangent", "secant"), "trapeze all outputs, 1000-state calls, ns/state"),
                               ("forces", "trapeze forces, 1000-state calls, ns/state")):
            t = []
            for _ in range(a.runs):
                t0 = time.perf_counter()
                for _ in range(100):
                    section.stiffness(small, model="trapeze", outputs=outputs)
                t.append((time.perf_counter() - t0) * 1e9)
            print(json.dumps(stats(label, t, 100 * 1000)))
    if a.what in ("all", "analyze"):
        for _ in range(5):
            vamflex.analyze(mesh)
        t = []
        for _ in range(max(a.runs, 101)):
            t0 = time.perf_counter()
            vamflex.analyze(mesh)
            t.append((time.perf_counter() - t0) * 1e3)
        print(json.dumps(stats("analyze seed 10x10 Q8, ms", t)))


if __name__ == "__main__":
    main()
