"""Spatial peer comparison: the SCARA pick (cases/scara_pick.toml) simulated with Exudyn (optional ``bench`` extra).

Model (written for this benchmark from Exudyn's item reference; no Exudyn example code is used):

* each link is a chain of ``ObjectBeamGeometricallyExact`` elements (Exudyn's two-node 3-D Simo-Reissner beam
  on ``NodeRigidBodyEP`` nodes: axial, two shear, torsion and biaxial bending strains, geometrically exact)
  with the tube's EA, GJ, EI_y, EI_z, rho A and the section inertia per length rho diag(I_p, I_y, I_z); the
  shear stiffness is ``shear_factor`` times the physical kappa G A (kappa = 0.5, thin tube) so that the beam
  behaves as om_flexarm's Euler-Bernoulli beams (the physical shear flexibility is reported separately);
* the joints are driven kinematically by ``GenericJoint``s locking all six relative coordinates between the
  previous link's tip node (the ground for link 1) and the link's root node, with the rotation about the joint
  axis offset by theta_k(t) - theta_k(0): om_flexarm's kinematics (each link's frame rides on the deformed
  tip of the previous link, then the joint offset, offset rotation and theta about the joint axis); the angles
  are ``case.make_trajectory().joint_motion(t)`` tabulated once and interpolated by cubic Hermite polynomials
  (theta and theta_dot) in plain Python inside the offset user functions;
* the tip bodies (actuator, end effector) are ``ObjectRigidBody``s with the case's mass and inertia tensor
  sharing the tip nodes; gravity acts on beams and bodies (``LoadMassProportional``);
* the start is the static equilibrium under gravity in the initial pose (``SolveStatic``), as the case's
  ``initial_state = "static"``; then implicit generalized-alpha integration with a fixed step, the tip node
  of the last link (the end effector, no offset) sampled on the case's output grid;
* the deviation is |r_E - r_E,rigid|, r_E,rigid the forward kinematics of the prescribed joint angles with
  rigid links (computed here from the case's joint data, not by om_flexarm).

Both spatial examples of docs/spatial.md are run at their optima: the SCARA pick (cases/scara_pick.toml; links in
a horizontal plane, gravity bends them out of it and twists link 1) and the articulated arm
(cases/articulated_3dof.toml; base yaw, shoulder, elbow).  om_flexarm is refined in elements per link, modes per
family and time step, Exudyn in elements per link and time step; a few Exudyn variants isolate the modelling
differences (shear flexibility, rotary inertia of bending, numerical damping, gravity).

Run: ``python benchmarks/peer_exudyn_spatial.py [--quick] [--example scara|articulated]`` (writes
benchmarks/peer_exudyn_spatial.json; about 7 min for both examples on the shared 2-core machine, --quick about 15 s).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
# the two examples of docs/spatial.md at their optima (the diameters given there, m)
EXAMPLES = {
    "scara": dict(case=ROOT / "cases" / "scara_pick.toml", design_m=(0.04531, 0.03661, 0.02776, 0.01994)),
    "articulated": dict(case=ROOT / "cases" / "articulated_3dof.toml",
                        design_m=(0.07015, 0.06887, 0.06172, 0.05170, 0.04001, 0.02784)),
}
KAPPA = 0.5                                         # shear correction of a thin circular tube
VERBOSE = int(__import__("os").environ.get("PEER_VERBOSE", "0"))


def import_exudyn(fast: bool = True):
    if fast:
        sys.exudynFast = True  # Exudyn's documented switch to its module without range checks
    import exudyn
    return exudyn


def tube(D, wall_ratio, E, G, rho):
    """Section properties of a circular tube (outer diameter D, wall wall_ratio D)."""
    d = D - 2.0 * wall_ratio * D
    A = math.pi / 4.0 * (D**2 - d**2)
    I = math.pi / 64.0 * (D**4 - d**4)
    return dict(A=A, I=I, J=2.0 * I, EA=E * A, EI=E * I, GJ=G * 2.0 * I, kGA=KAPPA * G * A, rhoA=rho * A,
                rhoI=rho * I)


def rotation(axis, angle):
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    c, s = math.cos(angle), math.sin(angle)
    ax = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return c * np.eye(3) + s * ax + (1.0 - c) * np.outer(a, a)


def z_to(axis):
    """A rotation taking the z axis to the unit ``axis`` (the joint frame of a GenericJoint)."""
    a = np.asarray(axis, dtype=float)
    a = a / np.linalg.norm(a)
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, a)
    if np.linalg.norm(v) < 1e-12:
        return np.eye(3) if a[2] > 0 else rotation([1.0, 0.0, 0.0], math.pi)
    return rotation(v, math.atan2(np.linalg.norm(v), float(z @ a)))


def rigid_end_effector(case, theta):
    """Rigid forward kinematics of the case's chain: theta (n, N) -> end effector (n, 3) in global axes."""
    m = case.model
    out = np.empty((len(theta), 3))
    for i, th in enumerate(theta):
        R, p = np.asarray(m.base_rotation, dtype=float), np.asarray(m.base_position_m, dtype=float)
        for k, link in enumerate(case.links):
            p = p + R @ np.asarray(link.joint_offset_m, dtype=float)
            R = R @ np.asarray(link.joint_rotation) @ rotation(link.joint_axis, th[k])
            p = p + R @ np.array([link.length_m, 0.0, 0.0])
        out[i] = p + R @ np.asarray(m.end_effector_offset_m, dtype=float)
    return out


def build_and_solve(case, diameters_m, n_el_per_link: int, steps: int, shear_factor: float = 10.0,
                    bending_rotary_inertia: bool = True, spectral_radius: float = 0.9, fast: bool = True,
                    newton_rtol: float = 1e-6, newton_atol: float = 1e-6, table_dt: float = 1e-4,
                    gravity: bool = True):
    """One Exudyn simulation; returns (t, r_E (n, 3), static r_E at t = 0, wall_s of SolveDynamic, wall_s of
    set-up and static solution)."""
    exu = import_exudyn(fast)
    import exudyn.itemInterface as ii
    from exudyn.rigidBodyUtilities import RotationMatrix2EulerParameters

    t_setup = time.perf_counter()
    traj = case.make_trajectory()
    T = case.trajectory.duration_s
    n_out = case.simulation.n_time_points
    th0 = np.asarray(traj.joint_motion(0.0)[0], dtype=float)
    g = np.asarray(case.model.gravity_m_s2, dtype=float) if gravity else np.zeros(3)
    D = np.asarray(diameters_m, dtype=float)
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    ground = mbs.AddObject(ii.ObjectGround())

    # prescribed joint angles: tabulated once, cubic Hermite interpolation in the offset user functions
    n_tab = int(round(T / table_dt))
    t_tab = np.linspace(0.0, T, n_tab + 1)
    TH, THD, _ = traj.joint_motion(t_tab)
    h_tab = T / n_tab
    tables = [(list(TH[:, k] - th0[k]), list(THD[:, k] * h_tab)) for k in range(len(case.links))]

    static = [True]   # the static solver runs its own load 'time' 0..1 s: hold the initial pose there

    def offset(k):
        p, m = tables[k]

        def uf(mbs_, t, itemNumber, par):
            if static[0]:
                return [0.0] * 6
            x = min(t, T) / h_tab
            i = min(max(int(x), 0), n_tab - 1)
            u = x - i
            u2 = u * u
            u3 = u2 * u
            return [0.0, 0.0, 0.0, 0.0, 0.0,
                    (2 * u3 - 3 * u2 + 1) * p[i] + (u3 - 2 * u2 + u) * m[i] + (-2 * u3 + 3 * u2) * p[i + 1]
                    + (u3 - u2) * m[i + 1]]
        return uf

    R_tip = np.asarray(case.model.base_rotation, dtype=float)          # previous tip frame (the base for k = 0)
    p_tip = np.asarray(case.model.base_position_m, dtype=float)
    parent = None                                                      # the previous link's tip node
    start = 0
    tip_nodes = []
    for k, link in enumerate(case.links):
        if link.section != "tube":
            raise ValueError(f"links.{k + 1}.section: the peer models tubes only, got {link.section!r}")
        n_d = len(link.outer_diameters_m)
        if n_el_per_link % n_d:
            raise ValueError(f"n_el_per_link: expected a multiple of {n_d}, got {n_el_per_link}")
        d_link = D[start:start + n_d]
        start += n_d
        E, G, rho = link.youngs_modulus_Pa, link.shear_modulus_Pa, link.density_kg_m3
        p0 = p_tip + R_tip @ np.asarray(link.joint_offset_m, dtype=float)
        R_off = R_tip @ np.asarray(link.joint_rotation)               # joint frame before theta
        R = R_off @ rotation(link.joint_axis, th0[k])                  # link frame in the initial pose
        ep = list(RotationMatrix2EulerParameters(R))
        le = link.length_m / n_el_per_link
        nodes = [mbs.AddNode(ii.NodeRigidBodyEP(referenceCoordinates=[*(p0 + i * le * R[:, 0]), *ep]))
                 for i in range(n_el_per_link + 1)]
        for i in range(n_el_per_link):
            s = tube(d_link[i * n_d // n_el_per_link], link.wall_ratio, E, G, rho)
            sec = exu.BeamSection()
            sec.stiffnessMatrix = np.diag([s["EA"], shear_factor * s["kGA"], shear_factor * s["kGA"], s["GJ"],
                                           s["EI"], s["EI"]])
            rot = s["rhoI"] if bending_rotary_inertia else 1e-6 * s["rhoI"]
            sec.inertia = np.diag([2.0 * s["rhoI"], rot, rot])
            sec.massPerLength = s["rhoA"]
            beam = mbs.AddObject(ii.ObjectBeamGeometricallyExact(nodeNumbers=[nodes[i], nodes[i + 1]], length=le,
                                                                 sectionData=sec))
            if gravity:
                mbs.AddLoad(ii.LoadMassProportional(markerNumber=mbs.AddMarker(ii.MarkerBodyMass(bodyNumber=beam)),
                                                    loadVector=list(g)))
        J = np.asarray(link.tip_inertia_kg_m2, dtype=float)
        if link.tip_mass_kg > 0:
            body = mbs.AddObject(ii.ObjectRigidBody(
                physicsMass=link.tip_mass_kg, physicsInertia=[J[0, 0], J[1, 1], J[2, 2], J[1, 2], J[0, 2], J[0, 1]],
                physicsCenterOfMass=list(np.asarray(link.tip_offset_m, dtype=float)), nodeNumber=nodes[-1]))
            if gravity:
                mbs.AddLoad(ii.LoadMassProportional(markerNumber=mbs.AddMarker(ii.MarkerBodyMass(bodyNumber=body)),
                                                    loadVector=list(g)))
        # joint frame J0: in the previous tip frame, offset, offset rotation, z along the joint axis;
        # J1 in the root node frame, equal to J0 in the initial pose; the offset turns J1 about z by theta - theta0
        A = z_to(link.joint_axis)
        off = np.asarray(link.joint_offset_m, dtype=float)
        if parent is None:
            m0 = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=ground,
                                                  localHT=exu.HT(rotation=R_off @ A, translation=p0)))
        else:
            m0 = mbs.AddMarker(ii.MarkerNodeRigid(nodeNumber=parent,
                                                  localHT=exu.HT(rotation=np.asarray(link.joint_rotation) @ A,
                                                                 translation=off)))
        m1 = mbs.AddMarker(ii.MarkerNodeRigid(nodeNumber=nodes[0],
                                              localHT=exu.HT(rotation=rotation(link.joint_axis, th0[k]).T @ A,
                                                             translation=[0.0, 0.0, 0.0])))
        mbs.AddObject(ii.GenericJoint(markerNumbers=[m0, m1], constrainedAxes=[1, 1, 1, 1, 1, 1],
                                      offsetUserFunction=offset(k)))
        parent = nodes[-1]
        tip_nodes.append(nodes[-1])
        R_tip, p_tip = R, p0 + link.length_m * R[:, 0]
    if any(case.model.end_effector_offset_m):
        raise ValueError("model.end_effector_offset_m: the peer samples the last tip node, expected zero")
    sensor = mbs.AddSensor(ii.SensorNode(nodeNumber=tip_nodes[-1], outputVariableType=exu.OutputVariableType.Position,
                                         storeInternal=True, writeToFile=False))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.staticSolver.newton.relativeTolerance = newton_rtol
    ss.staticSolver.newton.absoluteTolerance = newton_atol
    ss.staticSolver.verboseMode = VERBOSE
    ss.timeIntegration.endTime = T
    ss.timeIntegration.numberOfSteps = steps
    ss.timeIntegration.verboseMode = VERBOSE
    ss.timeIntegration.generalizedAlpha.spectralRadius = spectral_radius
    ss.timeIntegration.newton.relativeTolerance = newton_rtol
    ss.timeIntegration.newton.absoluteTolerance = newton_atol
    ss.solution.file.write = False
    ss.solution.sensors.writePeriod = T / (n_out - 1)
    ss.show.computationTime = False
    ss.show.statistics = False
    # static equilibrium in the initial pose (the offsets vanish at t = 0), then the dynamic start from it
    if gravity:   # without loads the undeformed pose is the equilibrium (and the static solver has nothing to do)
        mbs.SolveStatic(ss, showHints=VERBOSE > 0)
    r_static = np.asarray(mbs.GetNodeOutput(tip_nodes[-1], exu.OutputVariableType.Position))
    for kind in ("ODE2", "AE"):
        get = getattr(mbs.systemData, f"Get{kind}Coordinates")
        getattr(mbs.systemData, f"Set{kind}Coordinates")(get(exu.ConfigurationType.Current),
                                                         exu.ConfigurationType.Initial)
    static[0] = False
    setup_s = time.perf_counter() - t_setup
    t_start = time.perf_counter()
    mbs.SolveDynamic(ss, showHints=VERBOSE > 0)
    solve_s = time.perf_counter() - t_start
    data = np.asarray(mbs.GetSensorStoredData(sensor))
    return data[:, 0], data[:, 1:4], r_static, solve_s, setup_s


def element_check(n_el=16, shear_factor=10.0, fast=True):
    """Exudyn's beam as configured here, statically: a 0.4 m cantilever tube (D = 45 mm, the SCARA's material)
    along a tilted axis under a tip force in each transverse direction and a tip torque, against the closed forms
    P L^3 / 3 EI + P L / kappa G A (bending with the configured shear stiffness) and T L / G J (torsion).
    Returns the relative errors; the bending error falls as 1 / n_el^2 (two-node elements)."""
    exu = import_exudyn(fast)
    import exudyn.itemInterface as ii
    from exudyn.rigidBodyUtilities import RotationMatrix2EulerParameters

    E, nu, rho, L, D = 72.0e9, 0.3, 2700.0, 0.4, 0.045
    G = E / (2.0 * (1.0 + nu))
    s = tube(D, 0.1, E, G, rho)
    R = rotation([1.0, 2.0, 3.0], 0.7)                      # the link axes in global axes
    out = {}
    for load, (force, torque) in {"force_y": ([0.0, 50.0, 0.0], [0.0] * 3), "force_z": ([0.0, 0.0, 50.0], [0.0] * 3),
                                  "torque_x": ([0.0] * 3, [20.0, 0.0, 0.0])}.items():
        SC = exu.SystemContainer()
        mbs = SC.AddSystem()
        ep = list(RotationMatrix2EulerParameters(R))
        nodes = [mbs.AddNode(ii.NodeRigidBodyEP(referenceCoordinates=[*(i * L / n_el * R[:, 0]), *ep]))
                 for i in range(n_el + 1)]
        sec = exu.BeamSection()
        sec.stiffnessMatrix = np.diag([s["EA"], shear_factor * s["kGA"], shear_factor * s["kGA"], s["GJ"], s["EI"],
                                       s["EI"]])
        sec.inertia = np.diag([2.0 * s["rhoI"], s["rhoI"], s["rhoI"]])
        sec.massPerLength = s["rhoA"]
        for i in range(n_el):
            mbs.AddObject(ii.ObjectBeamGeometricallyExact(nodeNumbers=[nodes[i], nodes[i + 1]], length=L / n_el,
                                                          sectionData=sec))
        ground = mbs.AddObject(ii.ObjectGround())
        m0 = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=ground, localHT=exu.HT(rotation=R, translation=[0.0] * 3)))
        m1 = mbs.AddMarker(ii.MarkerNodeRigid(nodeNumber=nodes[0], localHT=exu.HT(rotation=np.eye(3),
                                                                                   translation=[0.0] * 3)))
        mbs.AddObject(ii.GenericJoint(markerNumbers=[m0, m1]))
        tip = mbs.AddMarker(ii.MarkerNodeRigid(nodeNumber=nodes[-1]))
        mbs.AddLoad(ii.Force(markerNumber=tip, loadVector=list(R @ force)))
        mbs.AddLoad(ii.Torque(markerNumber=tip, loadVector=list(R @ torque)))
        mbs.Assemble()
        ss = exu.SimulationSettings()
        ss.staticSolver.newton.relativeTolerance = 1e-6
        ss.staticSolver.newton.absoluteTolerance = 1e-6
        ss.staticSolver.verboseMode = VERBOSE
        ss.solution.file.write = False
        mbs.SolveStatic(ss, showHints=VERBOSE > 0)
        u = R.T @ np.asarray(mbs.GetNodeOutput(nodes[-1], exu.OutputVariableType.Displacement))
        Rt = R.T @ np.asarray(mbs.GetNodeOutput(nodes[-1], exu.OutputVariableType.RotationMatrix)).reshape(3, 3)
        if load == "torque_x":
            out[load] = math.atan2(Rt[2, 1], Rt[1, 1]) / (torque[0] * L / s["GJ"]) - 1
        else:
            j = 1 if load == "force_y" else 2
            P = force[j]
            out[load] = u[j] / (P * L**3 / (3.0 * s["EI"]) + P * L / (shear_factor * s["kGA"])) - 1
    return dict(n_el=n_el, shear_factor=shear_factor, rel_errors=out)


def deviation(case, t, rE):
    theta = case.make_trajectory().joint_motion(t)[0]
    return np.linalg.norm(rE - rigid_end_effector(case, np.atleast_2d(theta)), axis=1)


# om_flexarm refinements: (elements per link, modes per family (bending_z, bending_y, axial, torsion), max_step_s);
# the first row is the case file's own setting; (2, (4, 4, 2, 2)) is every mode of 2 elements (24 per link), and
# (4, (8, 8, 4, 4)) every mode of 4 elements (48 per link; SCARA only: the articulated arm takes 150 s there)
OURS_GRID = [(2, (2, 2, 1, 1), 1e-4), (2, (2, 2, 1, 1), 2.5e-5), (2, (4, 4, 2, 2), 1e-4), (4, (2, 2, 1, 1), 1e-4),
             (4, (4, 4, 2, 2), 1e-4), (4, (8, 8, 4, 4), 1e-4), (8, (2, 2, 1, 1), 1e-4), (8, (4, 4, 2, 2), 1e-4),
             (8, (4, 4, 2, 2), 2.5e-5)]
SKIP_OURS = {"articulated": [(4, (8, 8, 4, 4), 1e-4)]}
OURS_QUICK = [(2, (2, 2, 1, 1), 1e-4), (4, (4, 4, 2, 2), 1e-4)]
# Exudyn refinements: (elements per link, steps per output interval of the case's grid)
EXUDYN_GRID = [(2, 1), (4, 1), (4, 2), (8, 2), (8, 5), (16, 5), (16, 10), (16, 20), (32, 10)]
EXUDYN_QUICK = [(4, 2), (8, 2)]
# modelling variants on the (16, 5) model
VARIANTS = {"shear_factor_100": dict(shear_factor=100.0), "physical_shear": dict(shear_factor=1.0),
            "no_bending_rotary_inertia": dict(bending_rotary_inertia=False),
            "no_numerical_damping": dict(spectral_radius=1.0),
            # without gravity the start is at rest with vanishing residuals, where Newton's 1e-6 absolute
            # tolerance is not reached (articulated arm, 16 elements); 1e-4 changes the gravity run by 5e-9
            "no_gravity": dict(gravity=False, newton_atol=1e-4)}
VARIANT_MODEL = (16, 5)


def ours_overrides(n_el, modes, max_step, gravity=True):
    bz, by, ax, to = modes
    ov = [f"links.*.n_elements={n_el}", f"links.*.bending_z_modes={bz}", f"links.*.bending_y_modes={by}",
          f"links.*.axial_modes={ax}", f"links.*.torsion_modes={to}", f"simulation.max_step_s={max_step}"]
    return ov + ([] if gravity else ["model.gravity_m_s2=[0.0, 0.0, 0.0]"])


def run_ours(path, design, n_el, modes, max_step, gravity=True, repeats=1):
    import om_flexarm as of
    case = of.load_case(path, ours_overrides(n_el, modes, max_step, gravity))
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        r = of.simulate(case, design)
        walls.append(time.perf_counter() - t0)
    return r, statistics.median(walls)


def compare_example(name, quick=False, log=print):
    """om_flexarm's and Exudyn's convergence for one example, their agreement and the modelling variants."""
    import om_flexarm as of
    ex = EXAMPLES[name]
    path, design = ex["case"], ex["design_m"]
    case = of.load_case(path)
    n_int = case.simulation.n_time_points - 1
    run_ours(path, design, 2, (2, 2, 1, 1), 1e-4)                       # compile / warm
    ours_rows, ours_r = [], {}
    for n_el, modes, h in (OURS_QUICK if quick else OURS_GRID):
        if (n_el, modes, h) in SKIP_OURS.get(name, []):
            continue
        r, wall = run_ours(path, design, n_el, modes, h, repeats=1 if (quick or n_el * sum(modes) > 40) else 3)
        key = (n_el, modes, h)
        ours_r[key] = r
        i = int(np.argmax(r.deviation_m))
        ours_rows.append(dict(n_el_per_link=n_el, modes=dict(zip(("bending_z", "bending_y", "axial", "torsion"), modes)),
                              max_step_s=h, max_deviation_m=r.max_deviation_m, t_max_s=float(r.t_s[i]),
                              deviation_vector_at_max_m=[float(v) for v in r.deviation_vector_m[i]],
                              static_deviation_m=float(r.deviation_m[0]), rhs_evaluations=r.rhs_evaluations,
                              wall_s=wall))
        log(f"[{name}] om_flexarm {n_el} el/link, modes {modes}, h {h:g}: {r.max_deviation_m * 1e3:.5f} mm "
            f"(static {r.deviation_m[0] * 1e3:.5f} mm) in {wall:.2f} s")
    ours_case = ours_rows[0]
    ours_ref = ours_rows[-1] if quick else next(r for r in ours_rows if r["n_el_per_link"] == 8
                                                and r["modes"]["bending_z"] == 4 and r["max_step_s"] == 1e-4)
    ours_case_r = ours_r[OURS_GRID[0]]
    for r in ours_rows:
        r["rel_to_case"] = r["max_deviation_m"] / ours_case["max_deviation_m"] - 1
        r["rel_to_refined"] = r["max_deviation_m"] / ours_ref["max_deviation_m"] - 1

    ex_rows, ex_r = [], {}
    for n_el, k in (EXUDYN_QUICK if quick else EXUDYN_GRID):
        steps = k * n_int
        try:
            t, rE, r_static, solve_s, setup_s = build_and_solve(case, design, n_el, steps)
        except Exception as exc:          # a failed Newton iteration etc.
            ex_rows.append(dict(n_el_per_link=n_el, steps=steps, error=str(exc)))
            log(f"[{name}] exudyn {n_el} el/link, {steps} steps: FAILED {exc}")
            continue
        dev = deviation(case, t, rE)
        i = int(np.argmax(dev))
        ex_r[(n_el, k)] = (t, rE)
        rigid0 = rigid_end_effector(case, np.atleast_2d(case.make_trajectory().joint_motion(0.0)[0]))[0]
        ex_rows.append(dict(n_el_per_link=n_el, steps=steps, dt_s=case.trajectory.duration_s / steps,
                            max_deviation_m=float(dev[i]), t_max_s=float(t[i]),
                            deviation_vector_at_max_m=[float(v) for v in rE[i] - rigid_end_effector(case, np.atleast_2d(
                                case.make_trajectory().joint_motion(t[i])[0]))[0]],
                            static_deviation_m=float(np.linalg.norm(r_static - rigid0)), solve_s=solve_s,
                            setup_s=setup_s, rel_to_ours_case=float(dev[i]) / ours_case["max_deviation_m"] - 1,
                            rel_to_ours_refined=float(dev[i]) / ours_ref["max_deviation_m"] - 1))
        log(f"[{name}] exudyn {n_el:2d} el/link, {steps:5d} steps: {dev[i] * 1e3:.5f} mm "
            f"({ex_rows[-1]['rel_to_ours_case'] * 100:+.2f} % vs om_flexarm's case setting) solve {solve_s:.2f} s")
    good = [r for r in ex_rows if "error" not in r]
    finest = max(good, key=lambda r: (r["n_el_per_link"], r["steps"]))
    for r in good:
        r["rel_to_exudyn_finest"] = r["max_deviation_m"] / finest["max_deviation_m"] - 1
    # whole histories: the end-effector difference of om_flexarm's case setting from Exudyn's finest model
    t_f, rE_f = ex_r[(finest["n_el_per_link"], finest["steps"] // n_int)]
    if not np.allclose(t_f, ours_case_r.t_s, atol=1e-9):
        raise RuntimeError("the Exudyn sensor grid differs from the case's output grid")
    gap = np.linalg.norm(ours_case_r.end_effector_m - rE_f, axis=1)
    agreement = dict(
        ours_case_m=ours_case["max_deviation_m"], ours_refined_m=ours_ref["max_deviation_m"],
        exudyn_finest_m=finest["max_deviation_m"],
        exudyn_finest_model=dict(n_el_per_link=finest["n_el_per_link"], steps=finest["steps"]),
        rel_ours_case_to_exudyn_finest=ours_case["max_deviation_m"] / finest["max_deviation_m"] - 1,
        rel_ours_refined_to_exudyn_finest=ours_ref["max_deviation_m"] / finest["max_deviation_m"] - 1,
        max_history_gap_m=float(gap.max()), max_history_gap_over_max_deviation=float(gap.max() / finest["max_deviation_m"]),
        static_rel_ours_case_to_exudyn_finest=ours_case["static_deviation_m"] / finest["static_deviation_m"] - 1)
    agreement["within_2_percent"] = abs(agreement["rel_ours_case_to_exudyn_finest"]) <= 0.02
    log(f"[{name}] om_flexarm case setting {agreement['ours_case_m'] * 1e3:.5f} mm, refined "
        f"{agreement['ours_refined_m'] * 1e3:.5f} mm, Exudyn finest {agreement['exudyn_finest_m'] * 1e3:.5f} mm: "
        f"{agreement['rel_ours_case_to_exudyn_finest'] * 100:+.2f} % / {agreement['rel_ours_refined_to_exudyn_finest'] * 100:+.2f} %;"
        f" largest gap of the histories {agreement['max_history_gap_over_max_deviation'] * 100:.2f} % of the max deviation")

    variants = {}
    if not quick:
        n_el, k = VARIANT_MODEL
        base = next(r for r in good if (r["n_el_per_link"], r["steps"]) == (n_el, k * n_int))
        for vname, kw in VARIANTS.items():
            try:
                t, rE, r_static, solve_s, _ = build_and_solve(case, design, n_el, k * n_int, **kw)
            except Exception as exc:
                variants[vname] = dict(settings=kw, error=str(exc))
                continue
            dev = deviation(case, t, rE)
            variants[vname] = dict(settings=kw, max_deviation_m=float(dev.max()),
                                   rel_to_base=float(dev.max()) / base["max_deviation_m"] - 1, solve_s=solve_s)
            log(f"[{name}] exudyn variant {vname}: {dev.max() * 1e3:.5f} mm "
                f"({variants[vname]['rel_to_base'] * 100:+.2f} % vs the same model without the change)")
        r, _ = run_ours(path, design, *OURS_GRID[0], gravity=False)
        v = variants["no_gravity"]
        v["ours_case_m"] = r.max_deviation_m
        if "error" not in v:
            v["rel_exudyn_to_ours_case"] = v["max_deviation_m"] / r.max_deviation_m - 1
            log(f"[{name}] no gravity: om_flexarm {r.max_deviation_m * 1e3:.5f} mm, Exudyn "
                f"{v['max_deviation_m'] * 1e3:.5f} mm")
    return dict(case=str(Path(path).relative_to(ROOT)), design_m=list(design), n_time_points=n_int + 1,
                ours=ours_rows, exudyn=ex_rows, agreement=agreement, variants=variants,
                variant_model=dict(n_el_per_link=VARIANT_MODEL[0], steps=VARIANT_MODEL[1] * n_int))


def markdown(out) -> str:
    """The tables of docs/spatial.md ("The Exudyn peer") from the results."""
    L = []
    w = L.append
    pct = lambda v: f"{v * 100:+.2f} %"   # noqa: E731
    vec = lambda r: ", ".join(f"{c * 1e3:.3f}" for c in r["deviation_vector_at_max_m"])   # noqa: E731
    for name, ex in out["examples"].items():
        a = ex["agreement"]
        w(f"#### {name} (`{ex['case']}`, D = {', '.join(f'{d * 1e3:.2f}' for d in ex['design_m'])} mm)")
        w("")
        w("| om_flexarm: elements/link | modes per family (z, y, axial, torsion) | max_step_s | max deviation [mm] | "
          "static sag [mm] | vs refined | RHS evaluations | wall |")
        w("| --- | --- | --- | --- | --- | --- | --- | --- |")
        for r in ex["ours"]:
            m = r["modes"]
            w(f"| {r['n_el_per_link']} | {m['bending_z']}, {m['bending_y']}, {m['axial']}, {m['torsion']} | "
              f"{r['max_step_s']:g} | {r['max_deviation_m'] * 1e3:.5f} | {r['static_deviation_m'] * 1e3:.5f} | "
              f"{pct(r['rel_to_refined'])} | {r['rhs_evaluations']} | {r['wall_s']:.2f} s |")
        w("")
        w("| Exudyn: elements/link | steps (dt) | max deviation [mm] | static sag [mm] | vs Exudyn finest | "
          "vs om_flexarm case setting | solve |")
        w("| --- | --- | --- | --- | --- | --- | --- |")
        for r in ex["exudyn"]:
            if "error" in r:
                w(f"| {r['n_el_per_link']} | {r['steps']} | failed | | | | |")
                continue
            w(f"| {r['n_el_per_link']} | {r['steps']} ({r['dt_s'] * 1e3:.3g} ms) | {r['max_deviation_m'] * 1e3:.5f} | "
              f"{r['static_deviation_m'] * 1e3:.5f} | {pct(r['rel_to_exudyn_finest'])} | {pct(r['rel_to_ours_case'])} | "
              f"{r['solve_s']:.2f} s |")
        w("")
        f = a["exudyn_finest_model"]
        fin = next(r for r in ex["exudyn"] if (r["n_el_per_link"], r["steps"]) == (f["n_el_per_link"], f["steps"]))
        w(f"Agreement with Exudyn's finest model ({f['n_el_per_link']} elements/link, {f['steps']} steps, "
          f"{a['exudyn_finest_m'] * 1e3:.5f} mm): om_flexarm at the case's setting {a['ours_case_m'] * 1e3:.5f} mm "
          f"(**{pct(a['rel_ours_case_to_exudyn_finest'])}**), refined {a['ours_refined_m'] * 1e3:.5f} mm "
          f"({pct(a['rel_ours_refined_to_exudyn_finest'])}); static sag {pct(a['static_rel_ours_case_to_exudyn_finest'])}; "
          f"the largest distance between the two end-effector histories {a['max_history_gap_m'] * 1e6:.1f} um "
          f"({a['max_history_gap_over_max_deviation'] * 100:.2f} % of the max deviation). The deviation vector at "
          f"the peak: om_flexarm ({vec(ex['ours'][0])}) mm at t = {ex['ours'][0]['t_max_s']:.4g} s, Exudyn "
          f"({vec(fin)}) mm at t = {fin['t_max_s']:.4g} s.")
        w("")
        if ex["variants"]:
            vm = ex["variant_model"]
            w(f"Exudyn variants ({vm['n_el_per_link']} elements/link, {vm['steps']} steps; change of the max "
              "deviation): " + "; ".join(
                  f"{k.replace('_', ' ')} {pct(v['rel_to_base'])}" if "error" not in v else f"{k.replace('_', ' ')} failed"
                  for k, v in ex["variants"].items()) + ".")
            v = ex["variants"].get("no_gravity", {})
            if "rel_exudyn_to_ours_case" in v:
                w(f"Without gravity: Exudyn {v['max_deviation_m'] * 1e3:.5f} mm, om_flexarm (case setting) "
                  f"{v['ours_case_m'] * 1e3:.5f} mm ({pct(v['rel_exudyn_to_ours_case'])}).")
            w("")
    return "\n".join(L)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--markdown", action="store_true", help="print the tables of docs/spatial.md from --out, no run")
    ap.add_argument("--quick", action="store_true", help="two refinements of each code, no variants")
    ap.add_argument("--example", choices=sorted(EXAMPLES), action="append",
                    help="one example (repeatable; default: both)")
    ap.add_argument("--out", default=str(HERE / "peer_exudyn_spatial.json"))
    args = ap.parse_args(argv)
    if args.markdown:
        print(markdown(json.loads(Path(args.out).read_text())))
        return None
    import exudyn
    warnings.simplefilter("ignore", DeprecationWarning)
    out = dict(exudyn_version=exudyn.__version__, quick=args.quick,
               load_average_at_start=list(os.getloadavg()) if hasattr(os, "getloadavg") else None,
               settings=dict(shear_factor=10.0, kappa=KAPPA, spectral_radius=0.9, newton_rtol=1e-6, newton_atol=1e-6,
                             fast_module=True, bending_rotary_inertia=True), examples={})
    out["element_check"] = [element_check(n) for n in (4, 16, 64)]
    for c in out["element_check"]:
        print(f"[element] {c['n_el']} elements: relative errors " +
              ", ".join(f"{k} {v:+.2e}" for k, v in c["rel_errors"].items()))
    if args.example and Path(args.out).exists():     # one example re-run: the others keep their last results
        out["examples"] = json.loads(Path(args.out).read_text()).get("examples", {})
    for name in args.example or sorted(EXAMPLES, reverse=True):
        out["examples"][name] = compare_example(name, args.quick)
    Path(args.out).write_text(json.dumps(out, indent=2))
    return out


if __name__ == "__main__":
    main()
