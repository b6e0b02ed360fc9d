"""The IEA 15-MW blade from its windIO file: spanwise stiffness and mass, and one station's trapeze law.

Uses the windIO file the repository's tests carry (section-service/tests/data/iea15, Apache-2.0, IEA Wind
Task 37). Run: python python/examples/blade_spanwise.py [out.png]   (a few seconds; plot needs matplotlib)
"""

import sys
from pathlib import Path

import numpy as np

import vamflex

path = Path(__file__).resolve().parents[2] / "section-service" / "tests" / "data" / "iea15" / "IEA-15-240-RWT.yaml"
blade = vamflex.read_blade(path)
stations = np.linspace(0.0, 1.0, 11)
table = blade.table(stations)  # blade.csv as arrays: one parallel analysis per station

print(f"{'eta':>5} {'m (kg/m)':>10} {'EA (N)':>10} {'EI_flap':>10} {'EI_edge':>10} {'GJ':>10}")
for k, eta in enumerate(table["eta"]):
    print(f"{eta:5.2f} {table['mass_per_length_kg_m'][k]:10.1f} {table['EA_N'][k]:10.3e} "
          f"{table['EI_flap_Nm2'][k]:10.3e} {table['EI_edge_Nm2'][k]:10.3e} {table['GJ_Nm2'][k]:10.3e}")
# Mass by the trapezoidal rule over these 11 stations (the CLI's blade.csv at the default 50 stations is finer).
print(f"blade mass over these stations: {np.trapezoid(table['mass_per_length_kg_m'], table['span_m']):.0f} kg")

# One station as a full Section: the twist stiffening of the trapeze law under centrifugal tension.
(section,) = blade.analyze([0.5])
ea, gj = section.timoshenko_stiffness[0, 0], section.timoshenko_stiffness[3, 3]
for strain in (0.0, 1e-3, 2e-3):
    e = np.array([[strain, 0, 0, 1e-3, 0, 0]])
    k = section.stiffness(e, model="trapeze", outputs="tangent")
    print(f"γ11 = {strain:.0e}: ∂M1/∂κ1 = {k[0, 3, 3]:.4e} N·m² (linear GJ {gj:.4e})")

if len(sys.argv) > 1:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for name in ("EI_flap_Nm2", "EI_edge_Nm2", "GJ_Nm2"):
        ax.semilogy(table["span_m"], table[name], marker="o", label=name)
    ax.set_xlabel("span (m)")
    ax.set_ylabel("N·m²")
    ax.legend()
    fig.tight_layout()
    fig.savefig(sys.argv[1], dpi=120)
