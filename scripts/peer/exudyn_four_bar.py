#!/usr/bin/env python3
"""Independent nonlinear FE peer model of the flexible four-bar (rig file
experiments/rigs/four-bar.toml, `mechanism = "four-bar"`).

Model (SI units, planar; gravity and damping as in the rig file, which must
have gravity = 0 and coupler.damping_ratio = 0: the peer has neither):
  * ground pivots O2 = (0, 0) and O4 = (l0, 0).
  * crank: rigid, length l1, DRIVEN at constant speed, th1 = theta0 + omega t,
      A(t) = l1 (cos th1, sin th1).  As in exudyn_slider_crank.py the crank is
      not a body: the first coupler node's position coordinates are prescribed
      by two coordinate constraints with time-dependent offsets (its mass is
      irrelevant to the motion, exactly as in the engine's driven crank).
  * coupler: flexible, N planar ANCF cable elements (ObjectANCFCable2D:
      Euler-Bernoulli, geometrically exact axial strain and curvature, EA and
      EI of the rig's rectangle width x height, mass per length rho A,
      consistent mass, no rotary inertia of the section -- as the engine's
      beam).  Pin joint at A: only the nodal position is prescribed, the
      slope coordinates of the first node are free.
  * rocker: rigid body (NodeRigidBody2D + ObjectRigidBody2D), mass
      m3 = rocker.mass_per_length * l3 with its centre of mass at l3/2 and the
      inertia about O4 of the rig (default m3 l3^2 / 3, so m3 l3^2 / 12 about
      the centre of mass); revolute joints to the ground at O4 and to the last
      coupler node at B (ObjectJointRevolute2D, the coupler slope at B free).
  * initial state (t = 0): the rigid mechanism at th1 = theta0 on the rig's
      assembly branch (open: sin(th3 - th2) > 0), from the closed-form loop
      closure; the coupler straight and undeformed from A to B with the rigid
      velocity field v(s) = v_A + th2' e_z x (s e2) -- linear in s, so the ANCF
      nodal velocities and slope rates represent it exactly; the rocker
      rotating at th3'.  Zero elastic displacements and rates, as the engine
      starts (q = q' = 0).  Consistent initial accelerations by the solver.
  * output, sampled at the engine's times t_k = t_end k / (samples - 1):
      w_mid = (r_mid - r_A) . n, n = (-e_y, e_x), e = (r_B - r_A)/|r_B - r_A|
      (the coupler midpoint's deflection from its chord, positive to the
      chord's left: the engine's floating frame is the chord, so this is its
      w_mid = v(l2/2)), r_mid the material point at reference arclength l2/2;
      theta3 = the rocker's rotation (continuous), theta2 = angle of the chord.

Time integration: implicit, fixed step, trapezoidal rule (Newmark beta=1/4,
gamma=1/2, index-3 constraints), no numerical damping; full Newton.

Usage:
  python3 exudyn_four_bar.py --rig experiments/rigs/four-bar.toml --elements 32 \
      --step 1.25e-6 --out curve.csv [--omega W] [--l0 ..] [--l1 ..] [--l2 ..] [--l3 ..]
"""

import argparse
import math
import sys
import time
import tomllib

import numpy as np
import exudyn as exu
from exudyn.itemInterface import (
    NodePoint2DSlope1, NodePointGround, NodeRigidBody2D, ObjectANCFCable2D,
    ObjectRigidBody2D, ObjectGround, ObjectConnectorCoordinate, ObjectJointRevolute2D,
    MarkerNodeCoordinate, MarkerNodePosition, MarkerBodyPosition, SensorNode, SensorBody,
)


def load_rig(path, omega=None, l0=None, l1=None, l2=None, l3=None, t_end=None):
    """The peer's parameters from a four-bar rig file (lengths and speed may be
    overridden, as the engine's `--set` does)."""
    with open(path, "rb") as f:
        r = tomllib.load(f)
    if r.get("mechanism") != "four-bar":
        raise ValueError("not a four-bar rig file")
    c = r["coupler"]
    for key in ("inertia",):
        if key in c:
            raise ValueError("coupler.%s is not modelled by the peer" % key)
    if float(r.get("gravity", 0.0)) != 0.0:
        raise ValueError("the peer has no gravity")
    if float(c.get("damping_ratio", 0.0)) != 0.0:
        raise ValueError("the peer has no damping")
    if r["drive"].get("mode", "driven") != "driven":
        raise ValueError("the peer drives the crank at constant speed")
    p = dict(
        l0=float(r["ground"]["length"]), l1=float(r["crank"]["length"]),
        l2=float(c["length"]), l3=float(r["rocker"]["length"]),
        rho=float(c["density"]), E=float(c["youngs_modulus"]),
        width=float(c["width"]), height=float(c["height"]),
        rocker_mu=float(r["rocker"]["mass_per_length"]),
        rocker_inertia=r["rocker"].get("inertia"),
        rocker_flexible=r["rocker"].get("flexible"),
        omega=float(r["drive"]["omega"]), theta0=float(r["drive"].get("theta0", 0.0)),
        branch=r.get("initial", {}).get("branch", "open"),
        t_end=float(r["simulation"]["t_end"]), samples=int(r["simulation"]["samples"]),
    )
    for k, v in dict(omega=omega, l0=l0, l1=l1, l2=l2, l3=l3).items():
        if v is not None:
            p[k] = float(v)
    if t_end is not None:  # keep the rig's sample interval
        dt = p["t_end"] / (p["samples"] - 1)
        p["samples"] = int(round(float(t_end) / dt)) + 1
        p["t_end"] = float(t_end)
    return p


def assemble(p, th1):
    """Rigid position and velocity at crank angle th1 on the rig's branch:
    (th2, th3, dth2, dth3), by the law of cosines on the triangle A B O4."""
    l0, l1, l2, l3, w = p["l0"], p["l1"], p["l2"], p["l3"], p["omega"]
    ax, ay = l1 * math.cos(th1), l1 * math.sin(th1)
    dx, dy = l0 - ax, -ay
    d = math.hypot(dx, dy)
    ca = (l2 * l2 + d * d - l3 * l3) / (2.0 * l2 * d)
    if abs(ca) > 1.0:
        raise ValueError("the four-bar cannot assemble at th1 = %g" % th1)
    sign = 1.0 if p["branch"] == "open" else -1.0
    for cand in (1.0, -1.0):
        th2 = math.atan2(dy, dx) + cand * math.acos(ca)
        bx, by = ax + l2 * math.cos(th2), ay + l2 * math.sin(th2)
        th3 = math.atan2(by, bx - l0)
        if math.sin(th3 - th2) * sign > 0.0:
            break
    else:
        raise ValueError("no assembly on the %s branch" % p["branch"])
    # velocity loop: -l2 s2 w2 + l3 s3 w3 = l1 s1 w1, l2 c2 w2 - l3 c3 w3 = -l1 c1 w1
    a11, a12 = -l2 * math.sin(th2), l3 * math.sin(th3)
    a21, a22 = l2 * math.cos(th2), -l3 * math.cos(th3)
    r1, r2 = l1 * math.sin(th1) * w, -l1 * math.cos(th1) * w
    det = a11 * a22 - a12 * a21
    dth2 = (r1 * a22 - a12 * r2) / det
    dth3 = (a11 * r2 - r1 * a21) / det
    return th2, th3, dth2, dth3


def build_and_solve(p, n_el, h, newton_rel_tol=1e-6, newton_abs_tol=None, verbose=False,
                    e_factor=1.0, ea_factor=1.0, rocker_elements=8):
    """Build the Exudyn model, integrate it and return the sampled outputs
    (t, w_mid, theta2, theta3, chord, xA, yA, xB, yB) plus wall time."""
    l0, l1, l2, l3 = p["l0"], p["l1"], p["l2"], p["l3"]
    omega, th0 = p["omega"], p["theta0"]
    area = p["width"] * p["height"]
    inertia = p["width"] * p["height"] ** 3 / 12.0
    EA = ea_factor * e_factor * p["E"] * area
    EI = e_factor * p["E"] * inertia
    mu = p["rho"] * area
    m3 = p["rocker_mu"] * l3
    j3_o4 = p["rocker_inertia"] if p["rocker_inertia"] is not None else m3 * l3 * l3 / 3.0
    j3_cm = j3_o4 - m3 * (0.5 * l3) ** 2
    if j3_cm < 0.0:
        raise ValueError("rocker.inertia below m3 l3^2 / 4")

    th2, th3, dth2, dth3 = assemble(p, th0)
    c2, s2 = math.cos(th2), math.sin(th2)
    c3, s3 = math.cos(th3), math.sin(th3)
    ax, ay = l1 * math.cos(th0), l1 * math.sin(th0)
    vax, vay = -l1 * omega * math.sin(th0), l1 * omega * math.cos(th0)

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()

    # ---- coupler nodes (reference = straight rigid initial configuration) ----
    le = l2 / n_el
    nodes = []
    for i in range(n_el + 1):
        s = i * le
        nodes.append(mbs.AddNode(NodePoint2DSlope1(
            referenceCoordinates=[ax + s * c2, ay + s * s2, c2, s2],
            initialCoordinates=[0.0, 0.0, 0.0, 0.0],
            initialVelocities=[vax - dth2 * s * s2, vay + dth2 * s * c2,
                               -dth2 * s2, dth2 * c2])))
    elements = []
    for i in range(n_el):
        elements.append(mbs.AddObject(ObjectANCFCable2D(
            length=le, massPerLength=mu, bendingStiffness=EI, axialStiffness=EA,
            bendingDamping=0.0, axialDamping=0.0,
            nodeNumbers=[nodes[i], nodes[i + 1]],
            useReducedOrderIntegration=0)))

    # ---- ground ----
    n_ground = mbs.AddNode(NodePointGround(referenceCoordinates=[0, 0, 0]))
    m_ground = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=n_ground, coordinate=0))
    o_ground = mbs.AddObject(ObjectGround(referencePosition=[0, 0, 0]))

    # ---- driven crank pin A: prescribed displacement of node 0 ----
    def ux(mbs_, t, itemNumber, lOffset):
        return l1 * math.cos(th0 + omega * t) - ax

    def ux_t(mbs_, t, itemNumber, lOffset):
        return -l1 * omega * math.sin(th0 + omega * t)

    def uy(mbs_, t, itemNumber, lOffset):
        return l1 * math.sin(th0 + omega * t) - ay

    def uy_t(mbs_, t, itemNumber, lOffset):
        return l1 * omega * math.cos(th0 + omega * t)

    mA_x = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=0))
    mA_y = mbs.AddMarker(MarkerNodeCoordinate(nodeNumber=nodes[0], coordinate=1))
    mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[m_ground, mA_x],
                                            offsetUserFunction=ux, offsetUserFunction_t=ux_t))
    mbs.AddObject(ObjectConnectorCoordinate(markerNumbers=[m_ground, mA_y],
                                            offsetUserFunction=uy, offsetUserFunction_t=uy_t))

    m_o4 = mbs.AddMarker(MarkerBodyPosition(bodyNumber=o_ground, localPosition=[l0, 0.0, 0.0]))
    m_b = mbs.AddMarker(MarkerNodePosition(nodeNumber=nodes[-1]))
    flex = p.get("rocker_flexible")
    r_nodes, r_elements = [], []
    if flex is None:
        # ---- rigid rocker, pinned at O4 and to the coupler end B ----
        h3 = 0.5 * l3
        n_rocker = mbs.AddNode(NodeRigidBody2D(
            referenceCoordinates=[l0 + h3 * c3, h3 * s3, th3],
            initialCoordinates=[0.0, 0.0, 0.0],
            initialVelocities=[-h3 * s3 * dth3, h3 * c3 * dth3, dth3]))
        o_rocker = mbs.AddObject(ObjectRigidBody2D(mass=m3, inertia=j3_cm,
                                                   nodeNumber=n_rocker))
        m_r0 = mbs.AddMarker(MarkerBodyPosition(bodyNumber=o_rocker, localPosition=[-h3, 0.0, 0.0]))
        m_r1 = mbs.AddMarker(MarkerBodyPosition(bodyNumber=o_rocker, localPosition=[h3, 0.0, 0.0]))
        mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_o4, m_r0]))
        mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_r1, m_b]))
    else:
        # ---- flexible rocker: ANCF cable from O4 to B, pinned at both ends (slopes free),
        # straight with the rigid rotation's velocity field at t = 0. Its E I is the rig's
        # (youngs_modulus x second_moment); its E A is p["rocker_ea"] (the engine's rocker
        # has no axial field: a large E A approximates it).
        if p["rocker_inertia"] is not None:
            raise ValueError("a flexible rocker takes no rocker.inertia")
        ei_r = float(flex["youngs_modulus"]) * float(flex["second_moment"])
        ea_r = p["rocker_ea"]
        le3 = l3 / rocker_elements
        for i in range(rocker_elements + 1):
            s = i * le3
            r_nodes.append(mbs.AddNode(NodePoint2DSlope1(
                referenceCoordinates=[l0 + s * c3, s * s3, c3, s3],
                initialCoordinates=[0.0, 0.0, 0.0, 0.0],
                initialVelocities=[-dth3 * s * s3, dth3 * s * c3, -dth3 * s3, dth3 * c3])))
        for i in range(rocker_elements):
            r_elements.append(mbs.AddObject(ObjectANCFCable2D(
                length=le3, massPerLength=p["rocker_mu"], bendingStiffness=ei_r,
                axialStiffness=ea_r, bendingDamping=0.0, axialDamping=0.0,
                nodeNumbers=[r_nodes[i], r_nodes[i + 1]], useReducedOrderIntegration=0)))
        m_r0 = mbs.AddMarker(MarkerNodePosition(nodeNumber=r_nodes[0]))
        m_r1 = mbs.AddMarker(MarkerNodePosition(nodeNumber=r_nodes[-1]))
        mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_o4, m_r0]))
        mbs.AddObject(ObjectJointRevolute2D(markerNumbers=[m_r1, m_b]))

    # ---- sensors (every step, in memory) ----
    s_mid = 0.5 * l2
    k_mid = min(int(math.floor(s_mid / le + 1e-12)), n_el - 1)
    x_loc = s_mid - k_mid * le
    pos = exu.OutputVariableType.Position
    sA = mbs.AddSensor(SensorNode(nodeNumber=nodes[0], storeInternal=True, writeToFile=False,
                                  outputVariableType=pos))
    sB = mbs.AddSensor(SensorNode(nodeNumber=nodes[-1], storeInternal=True, writeToFile=False,
                                  outputVariableType=pos))
    sM = mbs.AddSensor(SensorBody(bodyNumber=elements[k_mid], localPosition=[x_loc, 0.0, 0.0],
                                  storeInternal=True, writeToFile=False, outputVariableType=pos))
    if flex is None:
        sR = mbs.AddSensor(SensorNode(nodeNumber=n_rocker, storeInternal=True, writeToFile=False,
                                      outputVariableType=exu.OutputVariableType.Coordinates))
    else:
        k3 = min(int(math.floor(0.5 * l3 / le3 + 1e-12)), rocker_elements - 1)
        sR = mbs.AddSensor(SensorBody(bodyNumber=r_elements[k3],
                                      localPosition=[0.5 * l3 - k3 * le3, 0.0, 0.0],
                                      storeInternal=True, writeToFile=False, outputVariableType=pos))

    mbs.Assemble()

    t_end = p["t_end"]
    n_steps = int(round(t_end / h))
    if abs(n_steps * h - t_end) > 1e-9 * t_end:
        raise ValueError("t_end must be an integer multiple of the step")
    n_out = p["samples"]
    dt_out = t_end / (n_out - 1)
    ratio = dt_out / h
    if abs(ratio - round(ratio)) > 1e-6:
        raise ValueError("the sample interval must be an integer multiple of the step")
    if newton_abs_tol is None:
        # as exudyn_slider_crank.py: Exudyn's residual has a round-off floor
        # growing with the stiffness; one full Newton iteration reaches it.
        newton_abs_tol = 1e-6 * e_factor * max(1.0, (n_el / 32.0) ** 2)

    ss = exu.SimulationSettings()
    ti = ss.timeIntegration
    ti.numberOfSteps = n_steps
    ti.endTime = t_end
    ti.startTime = 0.0
    ti.adaptiveStep = False
    ti.automaticStepSize = False
    ti.verboseMode = int(verbose)
    ti.newton.useModifiedNewton = False
    ti.newton.relativeTolerance = newton_rel_tol
    ti.newton.absoluteTolerance = newton_abs_tol
    ti.newton.maxIterations = 30
    ti.generalizedAlpha.computeInitialAccelerations = True
    ti.generalizedAlpha.useNewmark = True
    ti.generalizedAlpha.newmarkBeta = 0.25
    ti.generalizedAlpha.newmarkGamma = 0.5
    ti.generalizedAlpha.useIndex2Constraints = False
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = h
    ss.show.computationTime = False
    ss.show.statistics = False
    ss.linearSolver.solverType = exu.LinearSolverType.EigenSparse

    t0 = time.time()
    ok = mbs.SolveDynamic(ss, solverType=exu.DynamicSolverType.GeneralizedAlpha, showHints=True)
    wall = time.time() - t0
    if not ok:
        raise RuntimeError("Exudyn dynamic solver failed")

    def get(sensor):
        return np.asarray(mbs.GetSensorStoredData(sensor))

    dA, dB, dM, dR = get(sA), get(sB), get(sM), get(sR)
    t_all = dA[:, 0]
    t_out = t_end * np.arange(n_out) / (n_out - 1)
    idx = np.searchsorted(t_all, t_out - 0.5 * h)
    if np.any(idx >= len(t_all)) or np.max(np.abs(t_all[idx] - t_out)) > 1e-3 * h:
        raise RuntimeError("could not resample sensor data at output times")
    rA, rB, rM = dA[idx, 1:3], dB[idx, 1:3], dM[idx, 1:3]
    rocker_w_mid = None
    if flex is None:
        theta3 = th3 + dR[idx, 3]
    else:
        # the chord O4 -> B's angle, and the rocker midpoint's deflection from it
        c3v = rB - np.array([l0, 0.0])
        theta3 = th3 + np.unwrap(np.arctan2(c3v[:, 1], c3v[:, 0]) - th3)
        e3 = c3v / np.linalg.norm(c3v, axis=1)[:, None]
        n3 = np.column_stack([-e3[:, 1], e3[:, 0]])
        rocker_w_mid = np.sum((dR[idx, 1:3] - np.array([l0, 0.0])) * n3, axis=1)
    chord = rB - rA
    length = np.linalg.norm(chord, axis=1)
    e = chord / length[:, None]
    n = np.column_stack([-e[:, 1], e[:, 0]])
    w_mid = np.sum((rM - rA) * n, axis=1)
    theta2 = th2 + np.unwrap(np.arctan2(chord[:, 1], chord[:, 0]) - th2)
    # rocker tip from its rotation, against the coupler end (joint residual)
    tip = np.column_stack([l0 + l3 * np.cos(theta3), l3 * np.sin(theta3)])
    joint_b = np.max(np.linalg.norm(tip - rB, axis=1))
    return dict(t=t_out, w_mid=w_mid, theta2=theta2, theta3=theta3, chord=length,
                rocker_w_mid=rocker_w_mid,
                xA=rA[:, 0], yA=rA[:, 1], xB=rB[:, 0], yB=rB[:, 1], wall=wall,
                n_steps=n_steps, joint_b=joint_b, th2_0=th2, th3_0=th3)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rig", default="experiments/rigs/four-bar.toml")
    ap.add_argument("--omega", type=float, default=None, help="crank speed [rad/s] (default: the rig's)")
    for k in ("l0", "l1", "l2", "l3"):
        ap.add_argument("--" + k, type=float, default=None, help="length override [m]")
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--elements", type=int, default=32)
    ap.add_argument("--step", type=float, default=1.25e-6)
    ap.add_argument("--newton-rtol", type=float, default=1e-6)
    ap.add_argument("--newton-atol", type=float, default=None)
    ap.add_argument("--e-factor", type=float, default=1.0, help="multiply E (near-rigid check)")
    ap.add_argument("--ea-factor", type=float, default=1.0,
                    help="multiply the axial stiffness EA only (near-inextensible check)")
    ap.add_argument("--rocker-elements", type=int, default=8,
                    help="ANCF elements of a flexible rocker ([rocker.flexible])")
    ap.add_argument("--rocker-ea", type=float, default=None,
                    help="axial stiffness E A of a flexible rocker [N] (default: its E x "
                         "rocker.mass_per_length / coupler.density, the coupler's material)")
    ap.add_argument("--out", required=True,
                    help="CSV t,w_mid,theta3 (and rocker_w_mid with a flexible rocker)")
    ap.add_argument("--full-out", default=None,
                    help="optional CSV t,w_mid,theta2,theta3,chord,xA,yA,xB,yB")
    ap.add_argument("--verbose", type=int, default=0)
    a = ap.parse_args(argv)
    p = load_rig(a.rig, omega=a.omega, l0=a.l0, l1=a.l1, l2=a.l2, l3=a.l3, t_end=a.t_end)
    if p.get("rocker_flexible") is not None:
        f = p["rocker_flexible"]
        p["rocker_ea"] = (a.rocker_ea if a.rocker_ea is not None
                          else float(f["youngs_modulus"]) * p["rocker_mu"] / p["rho"])
    r = build_and_solve(p, a.elements, a.step, newton_rel_tol=a.newton_rtol,
                        newton_abs_tol=a.newton_atol, verbose=a.verbose, e_factor=a.e_factor,
                        ea_factor=a.ea_factor, rocker_elements=a.rocker_elements)
    cols, names = [r["t"], r["w_mid"], r["theta3"]], "t,w_mid,theta3"
    if r["rocker_w_mid"] is not None:
        cols.append(r["rocker_w_mid"])
        names += ",rocker_w_mid"
    np.savetxt(a.out, np.column_stack(cols), delimiter=",",
               header=names, comments="", fmt="%.12e")
    if a.full_out:
        np.savetxt(a.full_out, np.column_stack([r["t"], r["w_mid"], r["theta2"], r["theta3"],
                                                r["chord"], r["xA"], r["yA"], r["xB"], r["yB"]]),
                   delimiter=",", header="t,w_mid,theta2,theta3,chord,xA,yA,xB,yB",
                   comments="", fmt="%.12e")
    print("l0=%g l1=%g l2=%g l3=%g omega=%g N=%d h=%g steps=%d wall=%.1fs max|w_mid|=%.6e "
          "rms w_mid=%.6e max|B joint|=%.1e exudyn=%s"
          % (p["l0"], p["l1"], p["l2"], p["l3"], p["omega"], a.elements, a.step, r["n_steps"],
             r["wall"], np.max(np.abs(r["w_mid"])), np.sqrt(np.mean(r["w_mid"] ** 2)),
             r["joint_b"], exu.__version__), file=sys.stderr)


if __name__ == "__main__":
    main()
