"""The seed's flexible four-bar at several crank speeds Ω: peak out-of-plane displacement of C.

The peak is set mostly by the geometry (the 5° defect at C lifts the coupler where the mechanism passes its
flat configurations): on 2026-12-23 all four speeds gave 2.830 mm to four digits. The scene's initial velocities are the rigid-parallelogram field at Ω (bar 1 and bar 3 rotate at Ω, bar 2
translates at −Ω·0.12 m along x), so all three scale with Ω.

Run: python python/examples/four_bar_sweep.py [out.png]   (about a second per speed; plot needs matplotlib)
"""

import copy
import json
import sys
from pathlib import Path

import numpy as np

import vamflex

base = json.loads((Path(__file__).resolve().parents[2] / "scenes" / "four-bar.json").read_text())
runs = {}
for omega in (10.0, 15.0, 20.0, 25.0):
    scene = copy.deepcopy(base)
    scale = omega / 20.0
    scene["joints"][0]["phi"]["rate"] = omega
    for ic in scene["initial_conditions"]["bodies"]:
        for key in ("angular_velocity", "velocity"):
            if key in ic:
                ic[key] = [scale * v for v in ic[key]]
    r = vamflex.run(scene, figures=False)
    runs[omega] = r
    z = r["z_C"]
    print(f"Ω = {omega:4.1f} rad/s: peak |z_C| = {1e3 * np.abs(z).max():.6f} mm, {r.summary['steps']} steps, "
          f"{r.summary['wall_time_s']:.2f} s")

if len(sys.argv) > 1:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    for omega, r in runs.items():
        ax.plot(r.t, 1e3 * r["z_C"], label=f"Ω = {omega:g} rad/s")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("z_C (mm)")
    ax.legend()
    fig.savefig(sys.argv[1], dpi=120)
    print("wrote", sys.argv[1])
