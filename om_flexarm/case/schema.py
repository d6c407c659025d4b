"""The case-file schema: every key declared once (type, unit, default, bounds, meaning), and its check.

:data:`SCHEMA` is the one home of every case option: the loader (:mod:`om_flexarm.case.loading`), the
``--set`` overrides and ``docs/case-reference.md`` (:func:`case_reference_markdown`) all read it, and
errors name the file, the key path and what was expected, in one line (:class:`CaseError`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from ..model.integration import INTEGRATORS
from ..model.materials import library_markdown      # the materials a link's `material` names


class CaseError(ValueError):
    """A case file (or an override) is malformed; the message is one line naming the key."""


REQUIRED = object()


@dataclass(frozen=True)
class Key:
    name: str
    type: str            # "float", "int", "bool", "str", "floats", "matrix", "strs"
    unit: str
    default: Any
    desc: str
    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    choices: tuple | None = None
    length: int | None = None

    def expectation(self) -> str:
        parts = {"float": "a number", "int": "an integer", "bool": "true or false", "str": "a string",
                 "floats": "a list of numbers", "matrix": "a list of lists of numbers, all of one length",
                 "strs": "a list of strings"}[self.type]
        if self.length:
            parts = f"a list of {self.length} numbers"
        if self.choices:
            parts = "one of " + ", ".join(repr(c) for c in self.choices)
        if self.lo is not None or self.hi is not None:
            lo = "" if self.lo is None else f"{self.lo:g} {'<' if self.lo_open else '<='} "
            hi = "" if self.hi is None else f" {'<' if self.hi_open else '<='} {self.hi:g}"
            parts += f" with {lo}value{hi}"
        return parts


MATERIAL_DESC = ("a material of the library (om_flexarm.model.materials, listed below): gives youngs_modulus_Pa, "
                 "density_kg_m3 (and a spatial link's poisson_ratio), which may then be left out (a raw key given "
                 "as well must equal the material's value: a conflict is an error; `--set links.K.material=...` "
                 "replaces the link's raw keys), the S-N curve of the fatigue check, and [constraints] "
                 "allowable_stress_Pa when every link names a material and the case gives none (the smallest "
                 "of theirs); empty: the raw keys, no S-N data (fatigue not evaluated), nu = 0.3 for buckling")

# table name -> keys; "links" is an array of tables, one per link from the base
SCHEMA: dict[str, tuple[Key, ...]] = {
    "": (
        Key("name", "str", "", REQUIRED, "case name, used in file names of results"),
        Key("description", "str", "", "", "one-line description"),
    ),
    "links": (
        Key("length_m", "float", "m", REQUIRED, "undeformed link length (joint to joint)", lo=1e-3,
            hi=1e3),
        Key("n_elements", "int", "", REQUIRED, "beam finite elements in the link (multiple of the "
            "number of diameters)", lo=1, hi=512),
        Key("youngs_modulus_Pa", "float", "Pa", REQUIRED, "Young's modulus E", lo=1e5, hi=1e13),
        Key("density_kg_m3", "float", "kg/m^3", REQUIRED, "mass density rho", lo=1.0, hi=1e5),
        Key("wall_ratio", "float", "", 0.1, "tube wall thickness over outer diameter", lo=1e-3, hi=0.5),
        Key("outer_diameters_m", "floats", "m", REQUIRED, "initial outer diameters of the link's "
            "segments (the design variables)", lo=1e-4, hi=10.0),
        Key("tip_mass_kg", "float", "kg", 0.0, "point mass carried at the link tip (next actuator, "
            "or end effector and payload)", lo=0, hi=1e6),
        Key("tip_rotary_inertia_kg_m2", "float", "kg m^2", 0.0, "rotary inertia of the tip body", lo=0, hi=1e6),
        Key("bending_modes", "int", "", 2, "clamped-free bending modes kept (<= 2 n_elements)", lo=0, hi=1024),
        Key("axial_modes", "int", "", 1, "clamped-free axial modes kept (<= n_elements)", lo=0, hi=512),
        Key("modes_include_attached", "bool", "", False, "include the tip body in the eigenproblem"),
        Key("material", "str", "", "", MATERIAL_DESC),
        Key("basis", "str", "", "static-corrected", "the link's reduced basis: 'clamped-free', the kept modes only "
            "(the paper's: its case files name it); 'static-corrected', the kept modes plus the static shapes of "
            "the loads at the link's tip (planar: force along and across the link, moment; spatial: three forces, three moments), "
            "Rayleigh-Ritz orthogonalised against the modes, so that the link's static response to tip loads is "
            "exact at any mode count (the mode keys count the normal modes; the static shapes come on top; "
            "docs/basis.md)", choices=("clamped-free", "static-corrected")),
        Key("joint_stiffness_Nm_rad", "float", "N m/rad", 0.0, "torsional stiffness k of the joint at the link's "
            "base (its gear, Spong's flexible joint: the motor side and the link side are separate coordinates "
            "joined by k and joint_damping_Nms_rad; docs/joints.md); 0: a rigid joint, the paper's; give it on "
            "every link or on none", lo=0, hi=1e12),
        Key("joint_damping_Nms_rad", "float", "N m s/rad", 0.0, "viscous damping c of the joint's spring (a "
            "flexible joint only)", lo=0, hi=1e9),
        Key("rotor_inertia_kg_m2", "float", "kg m^2", 0.0, "inertia J_rotor of the motor's rotor about its axis, at "
            "the motor (before the gear): the drive sees N^2 J_rotor (N = gear_ratio); needed by flexible joints "
            "that are not prescribed ('torque', 'closed-loop' driving); on a rigid joint it adds N^2 J_rotor "
            "theta'' to the joint torque", lo=0, hi=1e6),
        Key("gear_ratio", "float", "", 1.0, "gear ratio N, motor speed over joint speed (the rotor's reflected "
            "inertia N^2 J_rotor)", lo=1e-3, hi=1e5),
    ),
    "trajectory": (
        Key("kind", "str", "", "cartesian_line", "'cartesian_line': straight end-effector line, two-link "
            "arms; 'joint_cycloidal': every joint cycloidal from initial to final angle; 'joint_waypoints': "
            "joint-space via points; 'cartesian_waypoints': straight end-effector segments through via points "
            "(rigid inverse kinematics)",
            choices=("cartesian_line", "joint_cycloidal", "joint_waypoints", "cartesian_waypoints")),
        Key("duration_s", "float", "s", 0.0, "duration T of the motion (required by cartesian_line and "
            "joint_cycloidal; the waypoint kinds take it from their segments and dwells)", lo=1e-3, hi=1e4),
        Key("initial_joint_angles_deg", "floats", "deg", REQUIRED, "initial relative joint angles "
            "(the elbow branch follows from them)", lo=-1e4, hi=1e4),
        Key("displacement_m", "floats", "m", [0.0, 0.0], "total end-effector displacement "
            "[Delta X, Delta Y] (cartesian_line)", length=2, lo=-1e4, hi=1e4),
        Key("final_joint_angles_deg", "floats", "deg", [], "final relative joint angles "
            "(joint_cycloidal)", lo=-1e4, hi=1e4),
        Key("waypoints_deg", "matrix", "deg", [], "joint_waypoints: the joint-angle targets after the start, "
            "one list of relative angles per waypoint", lo=-1e4, hi=1e4),
        Key("waypoints_m", "matrix", "m", [], "cartesian_waypoints: the end-effector targets [X, Y] after the "
            "start, one per waypoint", lo=-1e4, hi=1e4),
        Key("segment_durations_s", "floats", "s", [], "waypoint kinds: duration of each segment (one value "
            "for all, or one per segment)", lo=1e-3, hi=1e4),
        Key("dwell_s", "floats", "s", [], "waypoint kinds: rest at each interior waypoint (one value), or at "
            "every waypoint from the start to the end (one value each); none by default", lo=0, hi=1e4),
        Key("blend", "str", "", "cycloidal", "waypoint kinds: the point-to-point profile of each segment "
            "(zero velocity and acceleration at both ends)", choices=("cycloidal", "quintic")),
        Key("shaping", "str", "", "none", "input shaping of the joint reference (Singer and Seering 1990): 'zv' "
            "(two impulses, half a damped period) or 'zvd' (three, one period), tuned to the first mode of the "
            "linearised arm (links, joints, controller) at the final pose of the case's design: the reference is "
            "the sum of the impulses' delayed, scaled copies, and the motion lasts the shaper's duration longer "
            "(reported as its cycle-time penalty); planar cases; 'none' (docs/settling.md)",
            choices=("none", "zv", "zvd")),
    ),
    "model": (
        Key("kind", "str", "", "planar", "'planar': the paper's planar arm (the [[links]] and [model] keys of "
            "this reference); 'spatial': a 3-D arm of 12-DOF beams (the 'spatial' tables below, "
            "docs/spatial.md)", choices=("planar", "spatial")),
        Key("gravity_m_s2", "floats", "m/s^2", [0.0, 0.0], "gravity vector in the plane of motion "
            "(zero: horizontal plane)", length=2, lo=-1e3, hi=1e3),
        Key("geometric_stiffening", "bool", "", False, "centrifugal geometric stiffness of each link"),
        Key("rayleigh_alpha_1_s", "float", "1/s", 0.0, "mass-proportional Rayleigh damping", lo=0, hi=1e6),
        Key("rayleigh_beta_s", "float", "s", 0.0, "stiffness-proportional Rayleigh damping", lo=0, hi=1.0),
    ),
    "simulation": (
        Key("n_time_points", "int", "", 201, "uniform output points N_t on the motion [0, T] (a settle window "
            "adds its own at the same spacing)", lo=2, hi=10**6),
        Key("settle_time_s", "float", "s", 0.0, "simulated time after the motion ends, sampled at the motion's "
            "spacing T / (N_t - 1) and rounded up to a whole number of it", lo=0, hi=1e4),
        Key("driving", "str", "", "prescribed", "'prescribed' joint motion (an ideal servo: with flexible joints "
            "the motor side follows the reference, the link side is free on the spring), open-loop 'torque' "
            "(rigid inverse-dynamics torques, plus the rotors' N^2 J_rotor theta'') or 'closed-loop' (each drive "
            "follows the reference through the [control] controller; docs/joints.md); flexible joints and "
            "'closed-loop' need a compiled fixed-step integrator", choices=("prescribed", "torque", "closed-loop")),
        Key("integrator", "str", "", "esdirk4", "time integrator: fixed-step 'esdirk4' (implicit, 4th order, "
            "L-stable), 'rk4' (explicit, the reference) or 'trapezoidal' (implicit, A-stable), all three smooth in "
            "the design, or a SciPy solve_ivp method; a spatial case takes the same, default 'esdirk4' at 5e-4 s "
            "(max_step_s)",
            choices=INTEGRATORS),
        Key("rtol", "float", "", 1e-10, "relative tolerance (SciPy integrators)", lo=1e-13, hi=0.1),
        Key("atol", "float", "", 1e-12, "absolute tolerance (SciPy integrators)", lo=1e-15, hi=1.0),
        Key("max_step_s", "float", "s", 2.5e-3, "esdirk4, rk4, trapezoidal: upper bound of the fixed step (the "
            "step divides the output interval; rk4 refines it where it would be unstable); a spatial case's "
            "default is 5e-4 with esdirk4 (both spatial examples within 3e-4 of rk4 at 2.5e-5; "
            "tests/test_spatial_integrators.py), 1e-4 with rk4 or SciPy's, 2.5e-3 with 'trapezoidal'",
            lo=1e-7, hi=1.0),
        Key("kernel", "str", "", "compiled", "rk4: 'compiled' (numba) or the 'numpy' reference",
            choices=("compiled", "numpy")),
        Key("initial_state", "str", "", "static", "'static': start in gravity equilibrium; "
            "'undeformed'", choices=("static", "undeformed")),
        Key("deviation", "str", "", "position", "deviation from positions, or from 'displacement' "
            "since t = 0", choices=("position", "displacement")),
    ),
    "control": (
        Key("kp_Nm_rad", "floats", "N m/rad", REQUIRED, "proportional gain of each joint's controller from the base, "
            "at the gear's output", lo=0, hi=1e12),
        Key("kd_Nms_rad", "floats", "N m s/rad", REQUIRED, "derivative gain of each joint's controller (on the "
            "reference's rate minus the measured rate)", lo=0, hi=1e12),
        Key("ki_Nm_rad_s", "floats", "N m/(rad s)", [], "integral gain of each joint's controller (PID; empty or "
            "zeros: PD); the integral stops while the clip holds and the error would wind it further (conditional "
            "integration)", lo=0, hi=1e12),
        Key("feedback", "str", "", "motor", "the angle of the controller's P and I terms: 'motor' (the encoder on "
            "the motor, at the gear's output) or 'link' (a sensor on the link side of a flexible joint); the D term "
            "always takes the motor's rate (collocated damping: PD on the link side alone is unstable on a lightly "
            "damped joint); the same on rigid joints",
            choices=("motor", "link")),
        Key("feedforward", "str", "", "inverse-dynamics", "'inverse-dynamics': the rigid model's inverse "
            "dynamics along the reference (links and joints rigid) plus N^2 J_rotor theta_ref''; 'none'",
            choices=("inverse-dynamics", "none")),
        Key("peak_torque_Nm", "floats", "N m", [], "the drive torque of each joint is clipped at this peak (0: "
            "no clip); empty: [actuators] peak_torque_Nm, if given", lo=0, hi=1e9),
    ),
    "constraints": (
        Key("allowable_stress_Pa", "float", "Pa", 75e6, "allowable |stress| at every fibre point "
            "(spatial: the von Mises equivalent stress at every ring point)",
            lo=1.0, hi=1e12),
        Key("max_deviation_m", "float", "m", 1e-3, "allowable end-effector deviation", lo=1e-9, hi=1e3),
        Key("local_buckling", "bool", "", True, "local buckling of the designed walls (tube and rectangular "
            "sections; a 'given' section is not checked) as a time-dependent constraint, 1 + sigma / sigma_cr >= 0 "
            "at every stress point (normal stress sigma, tension positive; sigma_cr of om_flexarm.model.buckling), "
            "aggregated with the others; false: checked at the optimum and reported only (buckling_margin_min), "
            "as the paper's cases (cases/two_link_deploy*.toml) say, so that their histories and optimum are the "
            "paper's"),
        Key("fatigue_life_h", "float", "h", 0.0, "required fatigue life over the duty cycle (rainflow counting, "
            "Goodman, Miner; om_flexarm.model.fatigue) as a constraint of every stress point of a link with a "
            "material, 1 - life_required / life >= 0, and checked at the optimum (fatigue_margin); 0: no "
            "constraint, the life is reported only (fatigue_life_h)", lo=0, hi=1e9),
        Key("settle_time_s", "float", "s", 0.0, "settling window: from T + settle_time_s (T the end of the motion) "
            "to the end of the simulated post-motion window the end-effector deviation (its distance from the target, "
            "the joints holding the final pose) must stay within settle_tolerance_m, a time-dependent constraint "
            "aggregated with the others (the deviation's own limit max_deviation_m still holds over the whole "
            "history); needs settle_tolerance_m; the simulation continues for [simulation] settle_time_s after T "
            "(0: twice this settle time); 0: no settling constraint (docs/settling.md)", lo=0, hi=1e4),
        Key("settle_tolerance_m", "float", "m", 0.0, "settling tolerance: the largest end-effector deviation "
            "allowed after T + settle_time_s; also the tolerance of the settling time reported by simulate "
            "(settling_time_s); 0: none", lo=0, hi=1e3),
    ),
    "duty": (
        Key("cycles_per_hour", "float", "1/h", 0.0, "duty cycles per hour, one cycle being every task of the case "
            "in order; 0: back to back, 3600 s over the duration of one cycle", lo=0, hi=1e8),
    ),
    "design": (
        Key("lower_m", "float", "m", 0.005, "lower bound of every outer diameter", lo=1e-4, hi=10.0),
        Key("upper_m", "float", "m", 0.2, "upper bound of every outer diameter", lo=1e-4, hi=10.0),
        Key("objective", "str", "", "link-weight", "what is minimised: 'link-weight' (the links' structural "
            "weight, the paper), 'moving-mass' (the weight of the links plus every drive of [drives]; needs "
            "[drives]), 'cycle-time' (the motion time T, a design variable within min_duration_s and "
            "max_duration_s, the links' weight held below max_weight_N; docs/co-design.md) or 'weight-and-time' "
            "(the weighted sum W + time_weight_N_s T, T a design variable)",
            choices=("link-weight", "moving-mass", "cycle-time", "weight-and-time")),
        Key("gains", "str", "", "fixed", "'fixed': the [control] gains as given; 'free': every joint's kp and "
            "kd (and ki where it is > 0) are design variables beside the diameters, scaled by their initial values "
            "and bounded a factor gain_range either way (needs simulation.driving = 'closed-loop'; "
            "docs/co-design.md)", choices=("fixed", "free")),
        Key("gain_range", "float", "", 10.0, "free gains: each gain stays within its initial value divided and "
            "multiplied by this factor", lo=1.0, lo_open=True, hi=1e6),
        Key("max_weight_N", "float", "N", 0.0, "the links' weight limit, a constraint W <= max_weight_N (needed "
            "by, and only with, the 'cycle-time' and 'weight-and-time' objectives; 0: none)", lo=0, hi=1e9),
        Key("time_weight_N_s", "float", "N/s", 0.0, "'weight-and-time': what one second of motion time is worth "
            "in weight, the objective W + time_weight_N_s T (needed by, and only with, that objective)",
            lo=0, hi=1e9),
        Key("min_duration_s", "float", "s", 0.05, "'cycle-time', 'weight-and-time': lower bound of the motion "
            "time T", lo=1e-4, lo_open=False, hi=1e4),
        Key("max_duration_s", "float", "s", 10.0, "'cycle-time', 'weight-and-time': upper bound of the motion "
            "time T", lo=1e-4, hi=1e4),
    ),
    "actuators": (
        Key("peak_torque_Nm", "floats", "N m", [], "peak |torque| limit of each joint, from the base (0: no "
            "limit; empty: no limits); a time-dependent constraint in every task", lo=0, hi=1e9),
        Key("rms_torque_Nm", "floats", "N m", [], "RMS torque limit of each joint over each task (0: no "
            "limit; empty: no limits)", lo=0, hi=1e9),
    ),
}
# A spatial case (``[model] kind = "spatial"``, om_flexarm/case/spatial.py) reads its [[links]] and [model]
# tables with these keys instead; the other tables are shared.  Keys of the same meaning are the planar ones.
_SHARED_LINK_KEYS = ("length_m", "n_elements", "youngs_modulus_Pa", "density_kg_m3", "tip_mass_kg", "axial_modes",
                     "modes_include_attached", "basis")
_VECTOR = dict(length=3, lo=-1e4, hi=1e4)
# the joint's drive train (Spong's flexible joint, the rotor; om_flexarm.model.joints): the same keys in both kinds
JOINT_DRIVE_KEYS = ("joint_stiffness_Nm_rad", "joint_damping_Nms_rad", "rotor_inertia_kg_m2", "gear_ratio")
SCHEMA["spatial links"] = tuple(k for k in SCHEMA["links"] if k.name in _SHARED_LINK_KEYS[:4]) + (
    Key("poisson_ratio", "float", "", 0.3, "Poisson's ratio nu (shear modulus G = E / 2 (1 + nu))", lo=-1.0,
        hi=0.5, lo_open=True, hi_open=True),
    Key("section", "str", "", "tube", "cross-section: 'tube' (hollow circle, outer diameter D, wall "
        "wall_ratio D) or 'rectangular' (hollow rectangle, outer height D along the link's y, width "
        "aspect_ratio D along z, wall wall_ratio D; Bredt torsion), both designed; or 'given' (fixed, not "
        "designed: the properties area_m2, Iy_m4, Iz_m4, J_m4, torsion_shear_radius_m and stress_points_m "
        "below)", choices=("tube", "rectangular", "given")),
    Key("outer_diameters_m", "floats", "m", [], "initial outer dimension D of each segment (tube: "
        "diameter; rectangular: height), the design variables; required for 'tube' and 'rectangular', none "
        "for 'given'", lo=0, lo_open=True, hi=10.0),
    Key("wall_ratio", "float", "", 0.1, "wall thickness over D (rectangular: below half the smaller side); "
        "with [design] wall = 'free', the initial wall thickness over the initial D",
        lo=0, hi=0.5, lo_open=True),
    Key("aspect_ratio", "float", "", 1.0, "rectangular: outer width over outer height", lo=0.05, hi=20.0),
    Key("n_ring", "int", "", 8, "tube: stress points on the outer circle ('top' = +y, 'bottom', 'a045', ...; "
        "even, >= 8); a rectangle has 8 (mid-sides and corners)", lo=8, hi=360),
    Key("area_m2", "float", "m^2", 0.0, "given: cross-section area A (mass per length rho A); required with "
        "section = 'given'", lo=0, lo_open=True, hi=1.0),
    Key("Iy_m4", "float", "m^4", 0.0, "given: second moment I_y = int z^2 dA (bending out of the link's x-y "
        "plane, deflection w along z); required with section = 'given'", lo=0, lo_open=True, hi=1.0),
    Key("Iz_m4", "float", "m^4", 0.0, "given: second moment I_z = int y^2 dA (bending in the link's x-y plane, "
        "the planar model's I); required with section = 'given'", lo=0, lo_open=True, hi=1.0),
    Key("J_m4", "float", "m^4", 0.0, "given: torsion constant J (stiffness G J; at most I_y + I_z, equal for a "
        "circular section); required with section = 'given'", lo=0, lo_open=True, hi=1.0),
    Key("torsion_shear_radius_m", "float", "m", 0.0, "given: r_t, the largest torsional shear stress being "
        "T r_t / J (a circular section: its outer radius; a thin closed section: J / (2 A_m t)); required with "
        "section = 'given'", lo=0, lo_open=True, hi=10.0),
    Key("stress_points_m", "matrix", "m", [], "given: the stress points [y, z] of the section (link axes, from "
        "the centroid), at least one; the von Mises stress is constrained at each", lo=-10.0, hi=10.0),
    Key("stress_point_labels", "strs", "", [], "given: a distinct label for each stress point (default 'p1', "
        "'p2', ...), used in the stress labels L{k}E{e}N{n}-{label}"),
    Key("joint_axis", "floats", "", [0.0, 0.0, 1.0], "axis of the link's revolute joint, in the joint's offset "
        "frame (non-zero; normalised)", **_VECTOR),
    Key("joint_offset_m", "floats", "m", [0.0, 0.0, 0.0], "position of the joint in the frame at the previous "
        "link's (deformed) tip, the base frame for link 1", **_VECTOR),
    Key("joint_offset_axis", "floats", "", [0.0, 0.0, 1.0], "axis of the joint's fixed offset rotation (in the "
        "previous tip frame)", **_VECTOR),
    Key("joint_offset_angle_deg", "float", "deg", 0.0, "angle of the joint's fixed offset rotation", lo=-360.0,
        hi=360.0),
    Key("bending_z_modes", "int", "", 2, "clamped-free bending modes in the link's x-y plane (deflection v, "
        "the planar model's bending; <= 2 n_elements)", lo=0, hi=1024),
    Key("bending_y_modes", "int", "", 2, "clamped-free bending modes in the x-z plane (deflection w, out of "
        "a planar arm's plane; <= 2 n_elements)", lo=0, hi=1024),
) + tuple(k for k in SCHEMA["links"] if k.name == "axial_modes") + (
    Key("torsion_modes", "int", "", 1, "clamped-free torsion modes (<= n_elements)", lo=0, hi=512),
) + tuple(k for k in SCHEMA["links"] if k.name in ("modes_include_attached", "basis", "tip_mass_kg")) + (
    Key("tip_inertia_kg_m2", "matrix", "kg m^2", [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
        "inertia tensor of the tip body about its centre of mass, in tip-frame axes (3x3, symmetric, positive "
        "semi-definite)", lo=-1e6, hi=1e6),
    Key("tip_offset_m", "floats", "m", [0.0, 0.0, 0.0], "centre of mass of the tip body from the tip node, "
        "tip-frame axes", **_VECTOR),
) + tuple(k for k in SCHEMA["links"] if k.name == "material") + (
    Key("rigid", "bool", "", False, "true: the link is a rigid body (the keys of the next table), not a beam"),
) + tuple(k for k in SCHEMA["links"] if k.name in JOINT_DRIVE_KEYS)     # the drive train, as planar (docs/joints.md)
SCHEMA["spatial rigid links"] = (
    Key("rigid", "bool", "", True, "true: a rigid link (no modes, no design variables, no stress points; a "
        "yaw-and-shoulder base, a spherical wrist, an actuator housing); its mass is no part of the weight"),
    Key("length_m", "float", "m", 0.0, "distance from its joint to the next joint along the link's x axis (0: "
        "two joints at one point)", lo=0.0, hi=1e3),
    Key("mass_kg", "float", "kg", 0.0, "mass of the rigid body", lo=0.0, hi=1e6),
    Key("center_of_mass_m", "floats", "m", [0.0, 0.0, 0.0], "centre of mass of the body from the joint, in the "
        "link's axes", **_VECTOR),
    Key("inertia_kg_m2", "matrix", "kg m^2", [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
        "inertia tensor of the body about its centre of mass, in the link's axes (3x3, symmetric, positive "
        "semi-definite)", lo=-1e6, hi=1e6),
) + tuple(k for k in SCHEMA["spatial links"] if k.name.startswith("joint_") or k.name in JOINT_DRIVE_KEYS)
SCHEMA["spatial model"] = tuple(k for k in SCHEMA["model"] if k.name == "kind") + (
    Key("gravity_m_s2", "floats", "m/s^2", [0.0, 0.0, -9.81], "gravity, a global 3-vector", length=3, lo=-1e3,
        hi=1e3),
    Key("base_position_m", "floats", "m", [0.0, 0.0, 0.0], "position of the base frame (global)", **_VECTOR),
    Key("base_axis", "floats", "", [0.0, 0.0, 1.0], "axis of the base frame's rotation from the global axes "
        "(the mounting)", **_VECTOR),
    Key("base_angle_deg", "float", "deg", 0.0, "angle of the base frame's rotation", lo=-360.0, hi=360.0),
    Key("end_effector_offset_m", "floats", "m", [0.0, 0.0, 0.0], "end effector (the deviation's point) in the "
        "last link's tip frame, a rigid offset at most the arm's length (the sum of links.*.length_m) long",
        **_VECTOR),
) + tuple(k for k in SCHEMA["model"] if k.name != "kind" and k.name != "gravity_m_s2")

SCHEMA["spatial design"] = SCHEMA["design"] + (
    Key("wall", "str", "", "ratio", "'ratio': every designed segment's wall is wall_ratio D (the paper; one "
        "design variable D per segment); 'free': its wall thickness t is a second design variable (labels t11, "
        "t12, ... after every D; the initial t is wall_ratio D), within wall_lower_m, wall_upper_m and "
        "max_wall_ratio", choices=("ratio", "free")),
    Key("wall_lower_m", "float", "m", 0.0005, "free walls: lower bound of every wall thickness (the thinnest "
        "wall made)", lo=1e-5, hi=1.0),
    Key("wall_upper_m", "float", "m", 0.05, "free walls: upper bound of every wall thickness", lo=1e-5, hi=1.0),
    Key("max_wall_ratio", "float", "", 0.4, "free walls: largest wall thickness over the segment's smaller "
        "outer side (tube: D; rectangular: min(1, aspect_ratio) D), a linear constraint t <= max_wall_ratio "
        "side of the design (0.5 is a solid section)", lo=0, lo_open=True, hi=0.5, hi_open=True),
)

# [[tasks]]: a duty cycle of several moves; each task is a trajectory (the keys of [trajectory]) with a
# name and a payload carried at the end effector.  Without [[tasks]] the case has one task, [trajectory].
SCHEMA["tasks"] = (
    Key("name", "str", "", REQUIRED, "task name (a letter, then letters, digits or '_'), used in paths "
        "and reports"),
    Key("payload_kg", "float", "kg", 0.0, "payload added to the last link's tip mass during the task", lo=0,
        hi=1e6),
) + SCHEMA["trajectory"]

# [drives]: each joint's drive sized by its loads (om_flexarm/case/drives.py, docs/buildable.md).  Without it
# the tip masses of [[links]] are the drives, fixed, and nothing is sized.
SCHEMA["drives"] = (
    Key("catalog", "str", "", REQUIRED, "drive catalog: the name of a shipped one (om_flexarm/data/drives/"
        "NAME.toml, e.g. 'cubemars_ak') or a .toml file, relative to the case file"),
    Key("mode", "str", "", "continuous", "'continuous': each sized joint's rated torque is a design variable "
        "and its drive follows the catalog's fitted law (mass, rotor inertia, peak torque, speed); 'catalog': "
        "the same, then optimize snaps every joint to the smallest catalog unit that meets its limits and "
        "re-optimises the diameters with the drives fixed; 'fixed': every joint's unit is named in units",
        choices=("continuous", "catalog", "fixed")),
    Key("units", "strs", "", [], "per joint from the base: a catalog unit name fixes that joint's drive, '' "
        "sizes it (empty: every joint sized; mode 'fixed': every joint named)"),
    Key("initial_rated_torque_Nm", "floats", "N m", [], "per joint: the initial rated torque of a sized drive "
        "(empty: the geometric mean of the catalog's range)", lo=0, lo_open=True, hi=1e9),
    Key("tip_mass_is_drive", "bool", "", True, "true: the tip_mass_kg of a link whose tip carries a drive "
        "(every link but the last) is that drive, replaced by the sized one (a case's 2 kg elbow actuator "
        "becomes its drive); false: the sized drive's mass is added to it (brackets, housings); the tip's "
        "rotary inertia stays as given either way (catalogs give no housing inertia)"),
)
# a drive catalog file (om_flexarm/data/drives/*.toml): a [catalog] table and one [[drive]] table per unit
SCHEMA["drive catalog"] = (
    Key("name", "str", "", REQUIRED, "[catalog]: the catalog's name"),
    Key("description", "str", "", "", "[catalog]: one line on the units (family, gear ratio, voltage)"),
    Key("source", "str", "", "", "[catalog]: the datasheet(s) the numbers come from"),
)
SCHEMA["drive catalog units"] = (
    Key("name", "str", "", REQUIRED, "[[drive]]: unit name (unique in the catalog)"),
    Key("rated_torque_Nm", "float", "N m", REQUIRED, "rated (continuous) output torque", lo=0, lo_open=True,
        hi=1e7),
    Key("peak_torque_Nm", "float", "N m", REQUIRED, "peak output torque (>= rated)", lo=0, lo_open=True, hi=1e7),
    Key("max_speed_rad_s", "float", "rad/s", REQUIRED, "no-load output speed: the largest speed, and the end of "
        "the torque-speed line, drive torque <= peak (1 - speed / max_speed) at every instant of a task",
        lo=0, lo_open=True, hi=1e5),
    Key("mass_kg", "float", "kg", REQUIRED, "mass of the unit (motor, gear, housing)", lo=0, lo_open=True,
        hi=1e5),
    Key("rotor_inertia_kg_m2", "float", "kg m^2", REQUIRED, "rotor inertia reflected to the output (J_rotor "
        "N^2)", lo=0, lo_open=True, hi=1e5),
    Key("torsional_stiffness_Nm_rad", "float", "N m/rad", 0.0, "torsional stiffness at the output (0: not "
        "given in the datasheet, a rigid joint; given: the joint this unit drives is flexible at it, unless its link "
        "names joint_stiffness_Nm_rad; docs/joints.md)", lo=0, hi=1e12),
    Key("source", "str", "", REQUIRED, "where every number of this row comes from (datasheet, page, "
        "revision; and which numbers are uncertain)"),
)


def short_repr(value, limit: int = 60) -> str:
    """``repr(value)`` cut to ``limit`` characters, on one line; integers too long to print are described."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 200:
        return f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    try:
        text = repr(value)
    except (ValueError, RecursionError):      # e.g. an integer beyond Python's digit limit, deep nesting
        return f"a {type(value).__name__}"
    text = " ".join(text.split())
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _key_text(name) -> str:
    """A key name as written when it is plain (printable, short), else its cut repr."""
    if isinstance(name, str) and name.isprintable() and len(name) <= 40:
        return name
    return short_repr(name, 40)


def _finite_number(v) -> bool:
    """A bool-free int or float that is finite as a float (huge integers are not)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(float(v))
    except OverflowError:
        return False


def check_value(key: Key, value, where: str):
    def fail(got=value):
        raise CaseError(f"{where}: expected {key.expectation()}, got {short_repr(got)}")

    if key.type == "float":
        if not _finite_number(value):
            fail()
        value = float(value)
        values = [value]
    elif key.type == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            fail()
        values = [value]
    elif key.type == "bool":
        if not isinstance(value, bool):
            fail()
        return value
    elif key.type == "str":
        if not isinstance(value, str):
            fail()
        if key.choices and value not in key.choices:
            fail()
        return value
    elif key.type == "strs":
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            fail()
        return tuple(value)
    elif key.type == "matrix":
        if (not isinstance(value, list) or any(not isinstance(row, list) or not row
                                               or not all(_finite_number(v) for v in row) for row in value)
                or len({len(row) for row in value}) > 1):
            fail()
        value = tuple(tuple(float(v) for v in row) for row in value)
        values = [v for row in value for v in row]
    else:  # floats
        if not isinstance(value, list) or not all(_finite_number(v) for v in value):
            fail()
        if key.length is not None and len(value) != key.length:
            fail()
        value = tuple(float(v) for v in value)
        values = list(value)
    for v in values:
        if key.lo is not None and (v < key.lo or (key.lo_open and v == key.lo)):
            fail()
        if key.hi is not None and (v > key.hi or (key.hi_open and v == key.hi)):
            fail()
    return value


def check_table(table, keys: tuple[Key, ...], where: str, source: str) -> dict:
    prefix = f"{source}: {where}." if where else f"{source}: "
    if not isinstance(table, dict):
        raise CaseError(f"{source}: {where}: expected a table, got {short_repr(table)}")
    known = {k.name for k in keys}
    for name in table:
        if name not in known and not (where == "" and name in SCHEMA):
            raise CaseError(f"{prefix}{_key_text(name)}: unknown key (expected one of {', '.join(sorted(known))})")
    out = {}
    for key in keys:
        if key.name in table:
            out[key.name] = check_value(key, table[key.name], f"{prefix}{key.name}")
        elif key.default is REQUIRED:
            raise CaseError(f"{prefix}{key.name}: missing key, expected {key.expectation()}"
                            + (f" in {key.unit}" if key.unit else ""))
        else:
            out[key.name] = tuple(key.default) if isinstance(key.default, list) else key.default
    return out



def case_reference_markdown() -> str:
    """The case-file reference (docs/case-reference.md), generated from :data:`SCHEMA`."""
    lines = ["# Case-file reference", "",
             "Generated from `om_flexarm.case.SCHEMA` by `om-flexarm case-reference`; do not edit by hand.",
             "Every quantity is in SI units except angles, given in degrees as the key names say.",
             "Any key can be overridden on the command line with `--set table.key=value`; link keys with",
             "`--set links.K.key=value` (K = 1 for the link at the base) or `links.*.key=value` for all links.",
             ""]
    titles = {"": "Top level", "links": "`[[links]]` (one table per link, from the base)",
              "tasks": "`[[tasks]]` (optional: several tasks in one design; each also takes every "
                       "`[trajectory]` key)",
              "spatial links": '`[[links]]` of a spatial case (`[model] kind = "spatial"`, one table per link '
                               'from the base; docs/spatial.md)',
              "spatial rigid links": '`[[links]]` of a spatial case with `rigid = true` (a rigid body between '
                                     'two joints; docs/spatial.md)',
              "spatial model": '`[model]` of a spatial case (`kind = "spatial"`)',
              "spatial design": '`[design]` of a spatial case (`[model] kind = "spatial"`; docs/spatial.md)',
              "drives": "`[drives]` (optional: drives sized by their loads; docs/buildable.md)",
              "drive catalog": "Drive catalog files: `[catalog]` (om_flexarm/data/drives/*.toml)",
              "drive catalog units": "Drive catalog files: `[[drive]]` (one table per unit)",
              "duty": "`[duty]` (the duty cycle of the fatigue check: every task in order)",
              "control": '`[control]` (the joint controller of `[simulation] driving = "closed-loop"`; '
                         'docs/joints.md)'}
    for table, keys in SCHEMA.items():
        lines += [f"## {titles.get(table, f'`[{table}]`')}", "",
                  "| key | unit | default | allowed | meaning |", "| --- | --- | --- | --- | --- |"]
        for key in keys:
            default = "required" if key.default is REQUIRED else f"`{_toml_repr(key.default)}`"
            lines.append(f"| `{key.name}` | {key.unit or '-'} | {default} | {key.expectation()} | {key.desc} |")
        lines.append("")
    lines += ["## Materials (`links.K.material`)", "", library_markdown(), ""]
    return "\n".join(lines)


def _toml_repr(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_repr(v) for v in value) + "]"
    return f"{value:g}"
