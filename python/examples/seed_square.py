"""The seed paper's bar-1 section (a 0.26833 m square of an auxetic material, ν = −0.28): its properties.

Run: python python/examples/seed_square.py
"""

import numpy as np

import vamflex

material = vamflex.mesh.isotropic(E=555.55556e6, nu=-0.28, rho=44.44444)  # Pa, –, kg/m³
mesh = vamflex.mesh.rectangle(0.26833, 0.26833, 10, 10, material, kind="quad8")
section = vamflex.analyze(mesh)

np.set_printoptions(precision=5, linewidth=120)
print("section id:", section.id)
print("Timoshenko 6x6 [F1..M3] x [γ11, 2γ12, 2γ13, κ1, κ2, κ3] (N, N·m):")
print(section.timoshenko_stiffness)
print("classical 4x4 [F1, M1, M2, M3] x [γ11, κ1, κ2, κ3]:")
print(section.classical_stiffness)
print(f"mass per length {section.mass_per_length:.6g} kg/m, area {section.area:.6g} m²")
print("shear centre", section.shear_center, "tension centre", section.tension_center, "(m)")
GJ = section.timoshenko_stiffness[3, 3]
G = 555.55556e6 / (2 * (1 - 0.28))
print(f"GJ / (G a⁴) = {GJ / (G * 0.26833**4):.6f} (Saint-Venant: 0.140577)")
