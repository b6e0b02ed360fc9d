# Generates the Gmsh fixtures of section-service/tests/cli_gmsh.rs with the gmsh Python package (run once
# from this folder, e.g. with bench/.venv after `pip install gmsh`; the .msh files are committed).
import gmsh, sys
def mesh_and_write(path, order, quads, size):
    # quads: 0 for triangles, 4/8/16 for recombined quads (8 = incomplete second order, 16 = complete third)
    gmsh.option.setNumber("Mesh.MeshSizeMax", size)
    if quads:
        gmsh.option.setNumber("Mesh.RecombineAll", 1)
        gmsh.option.setNumber("Mesh.SecondOrderIncomplete", 1 if quads == 8 else 0)
    gmsh.model.mesh.generate(2)
    if order > 1:
        gmsh.model.mesh.setOrder(order)
    gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
    gmsh.write(path)
    gmsh.finalize()

def square(path, order, quads):
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("sq")
    # Two materials: left half "soft" and right half "hard", 0.2 x 0.1 m total, centred.
    s1 = gmsh.model.occ.addRectangle(-0.1, -0.05, 0, 0.1, 0.1)
    s2 = gmsh.model.occ.addRectangle(0.0, -0.05, 0, 0.1, 0.1)
    gmsh.model.occ.fragment([(2, s1)], [(2, s2)])
    gmsh.model.occ.synchronize()
    gmsh.model.addPhysicalGroup(2, [s1], 11, name="soft")
    gmsh.model.addPhysicalGroup(2, [s2], 12, name="hard")
    gmsh.model.addPhysicalGroup(1, [1], 13, name="edge")
    mesh_and_write(path, order, quads, 0.02)
square("two_halves_tri6.msh", 2, 0)
square("two_halves_quad8.msh", 2, 8)
square("two_halves_quad4.msh", 1, 4)
# Complete third order (16-node quads, type 36): exercises the reader's type-36 node order on Gmsh's own output.
square("two_halves_quad16.msh", 3, 16)

def tube(path, order, quads, ri=0.03, ro=0.05, size=0.006):
    # Circular tube, one physical surface "alu": curved edges, so high-order nodes sit on the arcs.
    gmsh.initialize()
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("tube")
    outer = gmsh.model.occ.addDisk(0, 0, 0, ro, ro)
    inner = gmsh.model.occ.addDisk(0, 0, 0, ri, ri)
    ring, _ = gmsh.model.occ.cut([(2, outer)], [(2, inner)])
    gmsh.model.occ.synchronize()
    gmsh.model.addPhysicalGroup(2, [ring[0][1]], 21, name="alu")
    mesh_and_write(path, order, quads, size)
tube("tube_quad16.msh", 3, 16)
tube("tube_quad8.msh", 2, 8)
