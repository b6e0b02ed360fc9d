"""Using a shared section service from a notebook-style script: the same Section interface as in-process,
with the analysis and the law's evaluations done (and cached) by the service.

Start a service first, e.g. `section-service serve --addr 127.0.0.1:8720 --cache-dir /tmp/vamflex-cache`, then
run: python python/examples/service_notebook.py [http://127.0.0.1:8720] [TOKEN]
"""

import sys

import numpy as np

import vamflex

url = sys.argv[1] if len(sys.argv) > 1 else "http://127.0.0.1:8720"
client = vamflex.Client(url, token=sys.argv[2] if len(sys.argv) > 2 else None)
print(client.health())

# In [1]: a section, analysed by the service (or found in its cache)
mesh = vamflex.mesh.rectangle(0.26833, 0.26833, 10, 10, vamflex.mesh.isotropic(555.55556e6, -0.28, 44.44444))
section = client.analyze(mesh)
print(section)

# In [2]: the same id in-process: a team's cache and a laptop agree on what a section is
local = vamflex.analyze(mesh)
assert local.id == section.id and np.array_equal(local.timoshenko_stiffness, section.timoshenko_stiffness)

# In [3]: the trapeze law at a few states, through the service
strains = np.array([[1e-4, 0, 0, 0.03, 0.07, 0.005], [2e-4, 0, 0, 0.0, 0.5, 0.0]])
forces, secant = section.stiffness(strains, outputs=("forces", "secant"))
print("forces (N, N·m):\n", forces)

# In [4]: 3-D stresses from a bending moment M2 = 1 kN·m
rec = section.recover(forces=[0, 0, 0, 0, 1e3, 0])
print("peak σ11 = %.4g Pa" % np.abs(rec.gauss["stress_beam"][:, 0]).max())
