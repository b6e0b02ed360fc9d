"""Write MH-104.yaml: the MH-104 blade section (station ST1 of Chen, Yu & Capellaro, Wind Energy 13 (2010)
497-516, doi:10.1002/we.372) as a two-station windIO blade of constant section, from the airfoil
coordinates, materials and layup listed in GXBeam.jl's section tests (MIT licence; README.md).

Segments are given there by chordwise break points x/c on both surfaces; windIO places layers by nd_arc,
so each break point becomes the nd_arc (arc length of the coordinate polyline from the suction-side
trailing edge, over the leading edge, to the pressure-side trailing edge, divided by its length) of the
point of the upper or lower surface at that x/c. Run: python3 make_mh104.py > MH-104.yaml
"""
import math

X = [1.00000000, 0.99619582, 0.98515158, 0.96764209, 0.94421447, 0.91510964, 0.88074158, 0.84177999,
     0.79894110, 0.75297076, 0.70461763, 0.65461515, 0.60366461, 0.55242353, 0.50149950, 0.45144530,
     0.40276150, 0.35589801, 0.31131449, 0.26917194, 0.22927064, 0.19167283, 0.15672257, 0.12469599,
     0.09585870, 0.07046974, 0.04874337, 0.03081405, 0.01681379, 0.00687971, 0.00143518, 0.00053606,
     0.00006572, 0.00001249, 0.00023032, 0.00079945, 0.00170287, 0.00354717, 0.00592084, 0.01810144,
     0.03471169, 0.05589286, 0.08132751, 0.11073805, 0.14391397, 0.18067874, 0.22089879, 0.26433734,
     0.31062190, 0.35933893, 0.40999990, 0.46204424, 0.51483073, 0.56767889, 0.61998250, 0.67114514,
     0.72054815, 0.76758733, 0.81168064, 0.85227225, 0.88883823, 0.92088961, 0.94797259, 0.96977487,
     0.98607009, 0.99640466, 1.00000000]
Y = [0.00000000, 0.00017047, 0.00100213, 0.00285474, 0.00556001, 0.00906779, 0.01357364, 0.01916802,
     0.02580144, 0.03334313, 0.04158593, 0.05026338, 0.05906756, 0.06766426, 0.07571157, 0.08287416,
     0.08882939, 0.09329359, 0.09592864, 0.09626763, 0.09424396, 0.09023579, 0.08451656, 0.07727756,
     0.06875796, 0.05918984, 0.04880096, 0.03786904, 0.02676332, 0.01592385, 0.00647946, 0.00370956,
     0.00112514, -0.00046881, -0.00191488, -0.00329201, -0.00470585, -0.00688469, -0.00912202,
     -0.01720842, -0.02488211, -0.03226730, -0.03908459, -0.04503763, -0.04986836, -0.05338180,
     -0.05551392, -0.05636585, -0.05605816, -0.05472399, -0.05254383, -0.04969990, -0.04637175,
     -0.04264894, -0.03859653, -0.03433153, -0.02996944, -0.02560890, -0.02134397, -0.01726049,
     -0.01343567, -0.00993849, -0.00679919, -0.00402321, -0.00180118, -0.00044469, 0.00000000]

CHORD = 1.9
PITCH_AXIS = 0.4750 / CHORD
PLY = 0.00053

# name: E1 E2 E3 G12 G13 G23 nu12 nu13 nu23 rho (Pa, kg/m^3)
MATERIALS = {
    "uni": (37.00e9, 9.00e9, 9.00e9, 4.00e9, 4.00e9, 4.00e9, 0.28, 0.28, 0.28, 1.86e3),
    "double": (10.30e9, 10.30e9, 10.30e9, 8.00e9, 8.00e9, 8.00e9, 0.30, 0.30, 0.30, 1.83e3),
    "gelcoat": (1e1, 1e1, 1e1, 1.0, 1.0, 1.0, 0.30, 0.30, 0.30, 1.83e3),
    "nexus": (10.30e9, 10.30e9, 10.30e9, 8.00e9, 8.00e9, 8.00e9, 0.30, 0.30, 0.30, 1.664e3),
    "balsa": (0.01e9, 0.01e9, 0.01e9, 2e5, 2e5, 2e5, 0.30, 0.30, 0.30, 0.128e3),
}

s = [0.0]
for i in range(1, len(X)):
    s.append(s[-1] + math.hypot(X[i] - X[i - 1], Y[i] - Y[i - 1]))
L = s[-1]
ile = min(range(len(X)), key=lambda i: X[i])


def arc(xc, upper):
    """nd_arc of the point at chord fraction xc on the upper (suction) or lower surface."""
    rng = range(0, ile) if upper else range(ile, len(X) - 1)
    for i in rng:
        a, b = X[i], X[i + 1]
        if min(a, b) <= xc <= max(a, b) and a != b:
            t = (xc - a) / (b - a)
            return (s[i] + t * (s[i + 1] - s[i])) / L
    raise ValueError(xc)


u = lambda xc: arc(xc, True)
lo = lambda xc: arc(xc, False)
B1, B2, B3 = 0.0041, 0.1147, 0.5366
LE = "LE"  # windIO's leading edge (the mesher's: the point of smallest x)
# The published layup is given by segments, each a stack laid inward from the outer surface: LE
# (layup1), nose (layup2), spar cap (layup3: double 17, uni 38, balsa, uni 37, double 16) and
# trailing-edge panel (layup4: double 17, balsa, double 16 at 0 deg). windIO stacks all layers in file
# order, a layer being of zero thickness where it is absent, so the order decides what a segment's
# laminate touches where it ends. As in the segment model (the PreVABS MH-104 example meshes it so),
# the trailing-edge panel's core and inner double-bias are their own layers, stacked above the spar
# cap's (at the spar's end the thin panel meets the cap's outer face, not its inner one), and the spar
# cap's core runs on CORE_RUN of the contour beyond the faces at both ends: the mesher tapers a layer
# end to zero, so a core ending with its faces would join the two faces at the tip, where the segment
# model ends the sandwich with a free face and the faces stay apart (docs/blade.md, "MH-104").
CORE_RUN = 0.005
# (name, material, plies or None, thickness, fibre angle deg, start, end), outer surface inwards;
# a start above the end wraps over the trailing edge. The published layup has one angle per layer in
# a frame running round the section in one sense (the same rotation about the outward normal
# everywhere); windIO's fiber_orientation turns the fibre towards the leading edge on both sides, so
# a published angle is written as is on the suction side and negated on the pressure side, and a
# layer that crosses the leading or trailing edge is written as its two halves.
LAYERS = [
    ("gelcoat", "gelcoat", 1, 0.000381, 0, 0.0, 1.0),
    ("nexus", "nexus", 1, 0.00051, 0, 0.0, 1.0),
    ("double_le_ss", "double", 18, 18 * PLY, 20, u(B1), LE),
    ("double_le_ps", "double", 18, 18 * PLY, -20, LE, lo(B1)),
    ("double_nose_ss", "double", 33, 33 * PLY, 20, u(B2), u(B1)),
    ("double_nose_ps", "double", 33, 33 * PLY, -20, lo(B1), lo(B2)),
    ("double_outer_ss", "double", 17, 17 * PLY, 20, 0.0, u(B2)),
    ("double_outer_ps", "double", 17, 17 * PLY, -20, lo(B2), 1.0),
    ("balsa_te", "balsa", 1, 0.003125, 0, lo(B3), u(B3)),
    ("double_inner_te_ss", "double", 16, 16 * PLY, 0, 0.0, u(B3)),
    ("double_inner_te_ps", "double", 16, 16 * PLY, 0, lo(B3), 1.0),
    ("cap_outer_ss", "uni", 38, 38 * PLY, 30, u(B3), u(B2)),
    ("cap_outer_ps", "uni", 38, 38 * PLY, -30, lo(B2), lo(B3)),
    ("balsa_cap_ss", "balsa", 1, 0.003125, 0, u(B3) - CORE_RUN, u(B2) + CORE_RUN),
    ("balsa_cap_ps", "balsa", 1, 0.003125, 0, lo(B2) - CORE_RUN, lo(B3) + CORE_RUN),
    ("cap_inner_ss", "uni", 37, 37 * PLY, 30, u(B3), u(B2)),
    ("cap_inner_ps", "uni", 37, 37 * PLY, -30, lo(B2), lo(B3)),
    ("double_inner_ss", "double", 16, 16 * PLY, 20, u(B3), u(B2)),
    ("double_inner_ps", "double", 16, 16 * PLY, -20, lo(B2), lo(B3)),
]
WEBS = [("web_front", 0.15), ("web_rear", 0.5)]
WEB_LAYERS = [("uni", 38, 38 * PLY), ("balsa", 1, 0.003125), ("uni", 38, 38 * PLY)]


def curve(v):
    return "{grid: [0.0, 1.0], values: [%r, %r]}" % (v, v)


def place(v):
    return "{fixed: %s}" % v if isinstance(v, str) else curve(v)


out = []
w = out.append
w("# MH-104 blade section (Chen, Yu & Capellaro 2010, station ST1) as a windIO v1 blade of constant")
w("# section; written by make_mh104.py from the data of GXBeam.jl's section tests (MIT). See README.md.")
w("components:")
w("  blade:")
w("    outer_shape_bem:")
w("      airfoil_position: {grid: [0.0, 1.0], labels: [MH104, MH104]}")
w("      chord: " + curve(CHORD))
w("      twist: " + curve(0.0))
w("      pitch_axis: " + curve(PITCH_AXIS))
w("      reference_axis:")
w("        x: " + curve(0.0))
w("        y: " + curve(0.0))
w("        z: {grid: [0.0, 1.0], values: [0.0, 1.0]}")
w("    internal_structure_2d_fem:")
w("      webs:")
for name, xc in WEBS:
    w("        - name: %s" % name)
    w("          start_nd_arc: " + curve(u(xc)))
    w("          end_nd_arc: " + curve(lo(xc)))
w("      layers:")
for name, mat, n, t, ang, a, b in LAYERS:
    w("        - name: %s" % name)
    w("          material: %s" % mat)
    w("          thickness: " + curve(t))
    w("          n_plies: " + curve(float(n)))
    w("          fiber_orientation: " + curve(math.radians(ang)))
    w("          start_nd_arc: " + place(a))
    w("          end_nd_arc: " + place(b))
for web, _ in WEBS:
    for k, (mat, n, t) in enumerate(WEB_LAYERS):
        w("        - name: %s_%d" % (web, k))
        w("          material: %s" % mat)
        w("          web: %s" % web)
        w("          thickness: " + curve(t))
        w("          n_plies: " + curve(float(n)))
        w("          fiber_orientation: " + curve(0.0))
w("airfoils:")
w("  - name: MH104")
w("    coordinates:")
w("      x: [%s]" % ", ".join("%.8f" % v for v in X))
w("      y: [%s]" % ", ".join("%.8f" % v for v in Y))
w("materials:")
for name, (e1, e2, e3, g12, g13, g23, n12, n13, n23, rho) in MATERIALS.items():
    w("  - name: %s" % name)
    w("    orth: 1")
    w("    rho: %r" % rho)
    w("    E: [%r, %r, %r]" % (e1, e2, e3))
    w("    G: [%r, %r, %r]" % (g12, g13, g23))
    w("    nu: [%r, %r, %r]" % (n12, n13, n23))
print("\n".join(out))
