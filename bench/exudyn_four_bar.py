"""Peer run of the seed's four-bar mechanism in Exudyn (PyPI `exudyn` 1.13.6), for the
side-by-side timing of BENCHMARKS.md. Run through bench/run_exudyn.sh (creates the venv).

Model (same data as scenes/four-bar.json, read from it):
- bars as chains of ObjectBeamGeometricallyExact (2-node, SE(3)) elements on NodeRigidBodyRotVecLG
  nodes; "same mesh" = the same number of nodes per bar as our 2/4/2 cubic mesh (7/13/7 nodes),
  i.e. 6/12/6 two-node elements (`--elements` changes it);
- joints as GenericJoint between node markers with the free rotation about the marker z axis,
  the joint frames rotated so that z is the joint axis (A, B, D: +z; C: (sin 5deg, 0, cos 5deg));
- the crank joint A fully constrained with a rotation offset Omega*t about z;
- initial conditions as in the scene (rigid parallelogram field at Omega);
- generalized-alpha (index 3), fixed step h, Newton relative tolerance 1e-6 (1e-8 does not converge).

Output: one Markdown table row per step size: h, wall time of SolveDynamic, steps, peak |z_C|,
and its error against `--ref` (our converged peak |z_C|, from `dynamics-engine bench`).
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np
import exudyn as exu
from exudyn.itemInterface import (SensorObject, ObjectGround, NodeRigidBodyRotVecLG, ObjectBeamGeometricallyExact,
                                  MarkerNodeRigid, MarkerBodyRigid, ObjectJointGeneric, SensorNode)
from exudyn.rigidBodyUtilities import RotationMatrix2RotationVector


def frame(e1, e2):
    e1 = np.asarray(e1, float) / np.linalg.norm(e1)
    e2 = np.asarray(e2, float)
    e2 = e2 - e1 * e1.dot(e2)
    e2 /= np.linalg.norm(e2)
    return np.column_stack([e1, e2, np.cross(e1, e2)])


def axis_frame(n):
    """A rotation whose third column is the unit vector n."""
    n = np.asarray(n, float) / np.linalg.norm(n)
    a = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = a - n * n.dot(a)
    e1 /= np.linalg.norm(e1)
    return np.column_stack([e1, np.cross(n, e1), n])


def build(scene, n_el, h, t_end, rho_inf):
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddObject(ObjectGround())
    omega = scene["joints"][0]["phi"]["rate"]
    ic = {b["body"]: b for b in scene.get("initial_conditions", {}).get("bodies", [])}
    nodes = {}
    for bi, body in enumerate(scene["bodies"]):
        p0, p1 = np.array(body["points"][0], float), np.array(body["points"][1], float)
        R = frame(p1 - p0, body["e2"])
        rv = list(RotationMatrix2RotationVector(R))
        K = np.array(body["section"]["stiffness"], float)
        M = np.array(body["section"]["mass"], float)
        sec = exu.BeamSection()
        sec.stiffnessMatrix = K
        sec.massPerLength = M[0][0]
        sec.inertia = M[3:, 3:]
        v = ic.get(body["name"], {})
        w = np.array(v.get("angular_velocity", [0, 0, 0]), float)
        about = np.array(v.get("about", [0, 0, 0]), float)
        v0 = np.array(v.get("velocity", [0, 0, 0]), float)
        ne = n_el[bi]
        ids = []
        for k in range(ne + 1):
            p = p0 + (p1 - p0) * k / ne
            vel = v0 + np.cross(w, p - about)
            w_local = R.T @ w  # body-frame angular velocity of the Lie-group node
            ids.append(mbs.AddNode(NodeRigidBodyRotVecLG(referenceCoordinates=list(p) + rv,
                                                         initialVelocities=list(vel) + list(w_local))))
        L = np.linalg.norm(p1 - p0) / ne
        for k in range(ne):
            mbs.AddObject(ObjectBeamGeometricallyExact(nodeNumbers=[ids[k], ids[k + 1]], length=L, sectionData=sec))
        nodes[body["name"]] = (ids, R, p0, p1)

    def node_at(name, point):
        ids, R, p0, p1 = nodes[name]
        ne = len(ids) - 1
        s = np.linalg.norm(np.array(point) - p0) / np.linalg.norm(p1 - p0)
        return ids[int(round(s * ne))], R

    crank = {}
    for j in scene["joints"]:
        Rn = axis_frame(j["axis"])
        markers, rots = [], []
        for name in j["bodies"]:
            if name == "ground":
                markers.append(mbs.AddMarker(MarkerBodyRigid(bodyNumber=ground, localPosition=list(j["point"]))))
                rots.append(Rn)
            else:
                nid, R = node_at(name, j["point"])
                markers.append(mbs.AddMarker(MarkerNodeRigid(nodeNumber=nid)))
                rots.append(R.T @ Rn)
        if j["type"] == "driven_revolute":
            def offset(mbs, t, itemNumber, par):
                return [0, 0, 0, 0, 0, par[5] * t]
            crank["rot"] = rots[0]
            crank["joint"] = mbs.AddObject(ObjectJointGeneric(markerNumbers=markers, constrainedAxes=[1, 1, 1, 1, 1, 1],
                                             rotationMarker0=rots[0], rotationMarker1=rots[1],
                                             offsetUserFunctionParameters=[0, 0, 0, 0, 0, omega],
                                             offsetUserFunction=offset))
        else:
            mbs.AddObject(ObjectJointGeneric(markerNumbers=markers, constrainedAxes=[1, 1, 1, 1, 1, 0],
                                             rotationMarker0=rots[0], rotationMarker1=rots[1]))
    nC, _ = node_at("bar2", [0.24, 0.12, 0.0])
    nB, _ = node_at("bar1", [0.0, 0.12, 0.0])
    sC = mbs.AddSensor(SensorNode(nodeNumber=nC, outputVariableType=exu.OutputVariableType.Position,
                                  storeInternal=True, writeToFile=False))
    sB = mbs.AddSensor(SensorNode(nodeNumber=nB, outputVariableType=exu.OutputVariableType.Position,
                                  storeInternal=True, writeToFile=False))
    # Reaction of the driven joint A in its ground-side frame: its component along bar 1's axis is the root
    # axial force F1 of bar 1 (up to the inertia of a zero-length piece), an independent check of our root1_F1.
    sA = mbs.AddSensor(SensorObject(objectNumber=crank["joint"], outputVariableType=exu.OutputVariableType.ForceLocal,
                                    storeInternal=True, writeToFile=False))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.timeIntegration.endTime = t_end
    ss.timeIntegration.numberOfSteps = int(round(t_end / h))
    ss.timeIntegration.generalizedAlpha.spectralRadius = rho_inf
    ss.timeIntegration.newton.relativeTolerance = 1e-6  # 1e-8 stalls (linear contraction ~0.74)
    ss.timeIntegration.verboseMode = 0
    ss.solutionSettings.writeSolutionToFile = False
    ss.solutionSettings.sensorsWritePeriod = h
    ss.displayStatistics = False
    ss.displayComputationTime = False
    ss.linearSolverType = exu.LinearSolverType.EigenSparse
    return mbs, ss, sC, sB, (sA, crank["rot"], omega)


def main():
    ap = argparse.ArgumentParser()
    here = os.path.dirname(os.path.abspath(__file__))
    ap.add_argument("--scene", default=os.path.join(here, "..", "scenes", "four-bar.json"))
    ap.add_argument("--elements", default="6,12,6")
    ap.add_argument("--steps", default="1e-4,5e-5,2.5e-5")
    ap.add_argument("--t-end", type=float, default=0.5)
    ap.add_argument("--rho-inf", type=float, default=0.8)
    ap.add_argument("--ref", type=float, default=float("nan"), help="our converged peak |z_C| in m")
    a = ap.parse_args()
    scene = json.load(open(a.scene))
    n_el = [int(x) for x in a.elements.split(",")]
    print(f"exudyn {exu.GetVersionString()}, elements {n_el} (2-node), generalized-alpha rho_inf {a.rho_inf}, "
          f"t_end {a.t_end} s")
    print("| Exudyn h [s] | wall [s] | steps | peak abs z_C [m] | peak abs z_B [m] | error vs our reference [m] | final z_C [m] | min axial reaction at A along bar 1 [N] |")
    print("|---|---|---|---|---|---|---|---|")
    for h in [float(x) for x in a.steps.split(",")]:
        mbs, ss, sC, sB, (sA, RA, omega) = build(scene, n_el, h, a.t_end, a.rho_inf)
        t0 = time.perf_counter()
        try:
            mbs.SolveDynamic(ss)
            ok = ""
        except Exception as e:  # report a failed run in the table instead of stopping
            ok = f" (failed: {str(e).splitlines()[0][:80]})"
        wall = time.perf_counter() - t0
        dC = mbs.GetSensorStoredData(sC)
        dB = mbs.GetSensorStoredData(sB)
        zc = np.abs(dC[:, 3]).max() if len(dC) else float("nan")
        zb = np.abs(dB[:, 3]).max() if len(dB) else float("nan")
        err = abs(zc - a.ref)
        dA = mbs.GetSensorStoredData(sA)
        if len(dA):
            phi = omega * dA[:, 0]
            axis1 = np.column_stack([-np.sin(phi), np.cos(phi), 0 * phi])  # bar 1's axis, initially +y
            f1 = ((dA[:, 1:4] @ RA.T) * axis1).sum(axis=1)
            k = int(np.argmin(f1))
            f1_txt = f"{f1[k]:.5e} at t = {dA[k, 0]:.4f}"
        else:
            f1_txt = "nan"
        print(f"| {h:g} | {wall:.3f} | {int(round(a.t_end / h))} | {zc:.6e} | {zb:.6e} | {err:.2e} | {dC[-1, 3]:.4e} | {f1_txt} |{ok}")
        sys.stdout.flush()


if __name__ == "__main__":
    main()
