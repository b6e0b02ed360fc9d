"""The trapeze law of the seed square over a grid of (κ1, κ2): the torsional tangent stiffness ∂M1/∂κ1
grows with the bending curvature κ2 (the trapeze effect). One vectorized call evaluates the whole grid.

Run: python python/examples/stiffness_surface.py [out.png]   (the figure needs matplotlib)
"""

import sys

import numpy as np

import vamflex

material = vamflex.mesh.isotropic(E=555.55556e6, nu=-0.28, rho=44.44444)
section = vamflex.analyze(vamflex.mesh.rectangle(0.26833, 0.26833, 10, 10, material))

k1 = np.linspace(-0.2, 0.2, 81)  # 1/m
k2 = np.linspace(-0.6, 0.6, 121)  # 1/m
K1, K2 = np.meshgrid(k1, k2)
strains = np.zeros((K1.size, 6))
strains[:, 3] = K1.ravel()
strains[:, 4] = K2.ravel()
tangent = section.stiffness(strains, model="trapeze", outputs="tangent")  # (n, 6, 6)
ratio = (tangent[:, 3, 3] / section.timoshenko_stiffness[3, 3]).reshape(K1.shape)
print(f"{strains.shape[0]} states; K11(κ) / GJ from {ratio.min():.5f} to {ratio.max():.5f}")

if len(sys.argv) > 1:
    import matplotlib

    matplotlib.use("Agg")
    import vamflex.plot

    ax = vamflex.plot.surface(k1, k2, ratio, labels=("κ1 (1/m)", "κ2 (1/m)", "∂M1/∂κ1 / GJ"))
    ax.figure.savefig(sys.argv[1], dpi=120)
    print("wrote", sys.argv[1])
