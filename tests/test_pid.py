"""Integral action (``[control] ki_Nm_rad_s > 0``, issue 24) on a single rigid link, each against an independent
number:

1. a constant disturbance (gravity on a horizontal link, a step at t = 0 with no feedforward): PD leaves the
   closed-form steady-state error ``d / kp``, PID drives it to zero;
2. the whole response of each loop against the solution of its linear ODE written from the roots of its
   characteristic polynomial (PD: ``J s^2 + kd s + kp``, PID: ``J s^3 + kd s^2 + kp s + ki``), to 1e-3 of the
   response's peak;
3. the conditional integration (anti-windup): while the drive is clipped at its peak torque and the error would
   wind the integral further, the integral is held; a plain integrator would have gathered the integral of the
   error over the clipped stretch.

The link is a tube of E = 1e13 Pa on a rigid joint, so that its inertia about the joint is the rigid tube's
``rho A L^3 / 3`` plus the tip mass's ``m L^2`` (no rotor), and its static moment ``rho A L^2 / 2 + m L`` gives the
gravity torque ``d = g (rho A L^2 / 2 + m L) cos(theta)``: at theta = 0 (horizontal) it is constant to
``theta^2 / 2``, below 1e-6 for the millirad errors here.
"""
import numpy as np
import pytest

from om_flexarm.case.document import case_from_dict

L, D, WALL, RHO, TIP_MASS, G = 0.5, 0.08, 0.1, 2700.0, 1.0, 9.81
AREA = np.pi / 4 * (D ** 2 - (D * (1 - 2 * WALL)) ** 2)
J = RHO * AREA * L ** 3 / 3 + TIP_MASS * L ** 2                  # kg m^2 about the joint
LOAD = G * (RHO * AREA * L ** 2 / 2 + TIP_MASS * L)             # N m, the gravity torque at theta = 0
KP, KD, KI = 1.0e4, 70.0, 2.0e5        # about 24 Hz, damping ratio 0.5 for PD; ki / kp = 20 1/s
T_MOVE, N_T, WINDOW = 0.05, 11, 1.5    # 5 ms samples


def link_case(control, window=WINDOW, final_deg=0.0, gravity=True, duration=T_MOVE, n=N_T):
    """The rigid link on a rigid joint under closed-loop control, holding 0 degrees (or moving to ``final_deg``)."""
    doc = {"name": "pid_link",
           "links": [{"length_m": L, "n_elements": 1, "youngs_modulus_Pa": 1e13, "density_kg_m3": RHO,
                      "wall_ratio": WALL, "outer_diameters_m": [D], "tip_mass_kg": TIP_MASS, "bending_modes": 1,
                      "axial_modes": 0, "basis": "clamped-free"}],
           "trajectory": {"kind": "joint_cycloidal", "duration_s": duration, "initial_joint_angles_deg": [0.0],
                          "final_joint_angles_deg": [final_deg]},
           "model": {"gravity_m_s2": [0.0, -G if gravity else 0.0]},
           "simulation": {"driving": "closed-loop", "integrator": "rk4", "max_step_s": 2e-4, "n_time_points": n,
                          "settle_time_s": window},
           "control": {"feedforward": "none", **control},
           "design": {"upper_m": 0.2}}
    return case_from_dict(doc, "<pid link>")


@pytest.fixture(scope="module")
def responses():
    pd = link_case({"kp_Nm_rad": [KP], "kd_Nms_rad": [KD]}).simulate()
    pid = link_case({"kp_Nm_rad": [KP], "kd_Nms_rad": [KD], "ki_Nm_rad_s": [KI]}).simulate()
    return pd, pid


def modal_solution(coefficients, initial, t, offset=0.0):
    """``offset + sum_i c_i exp(r_i t)``, ``r_i`` the roots of the polynomial ``coefficients`` (distinct), the
    ``c_i`` matching ``initial`` = (x(0), x'(0), ...) (a Vandermonde system in the roots)."""
    r = np.roots(coefficients)
    V = np.vander(r, len(r), increasing=True).T          # row k: r_i^k
    c = np.linalg.solve(V, np.asarray(initial, dtype=complex) - np.r_[offset, np.zeros(len(r) - 1)])
    return offset + np.real(np.exp(np.outer(t, r)) @ c)


def test_pd_leaves_the_load_over_kp_and_pid_removes_it(responses):
    pd, pid = responses
    assert pd.theta_rad[-1, 0] == pytest.approx(-LOAD / KP, rel=1e-4)          # the link sags by d / kp
    assert pd.joints.drive_torque_Nm[-1, 0] == pytest.approx(LOAD, rel=1e-4)
    assert abs(pid.theta_rad[-1, 0]) < 1e-4 * LOAD / KP                          # integral action: no error left
    assert pid.joints.drive_torque_Nm[-1, 0] == pytest.approx(LOAD, rel=1e-6)   # all of it from the integral
    assert np.min(pid.theta_rad[:, 0]) < -0.5 * LOAD / KP                        # (it did sag on the way)


def test_the_loops_follow_the_roots_of_their_characteristic_polynomials(responses):
    """From rest at theta = 0 the load enters as a step: PD, J theta'' + kd theta' + kp theta = -d, settles at -d /
    kp; PID, differentiated once, J theta''' + kd theta'' + kp theta' + ki theta = 0 with theta''(0) = -d / J."""
    pd, pid = responses
    t = pd.t_s
    pd_exact = modal_solution([J, KD, KP], [0.0, 0.0], t, offset=-LOAD / KP)
    pid_exact = modal_solution([J, KD, KP, KI], [0.0, 0.0, -LOAD / J], t)
    for r, exact in ((pd, pd_exact), (pid, pid_exact)):
        peak = np.max(np.abs(exact))
        assert np.max(np.abs(r.theta_rad[:, 0] - exact)) < 1e-3 * peak      # measured 4e-5 (PD), 5e-5 (PID)
    # the PID loop's dominant pair, from the polynomial, is what the response rings at: a third real pole
    roots = np.roots([J, KD, KP, KI])
    assert np.sum(np.abs(np.imag(roots)) > 0) == 2 and np.all(np.real(roots) < 0)


def test_the_integral_is_held_while_the_clip_holds():
    """A 20 degree move in 50 ms without feedforward on a drive clipped at 30 N m (no gravity; a softer loop, kp =
    300 N m/rad, so that it leaves the clip once the link has caught up): the drive runs at its peak while the link
    falls behind.  The integral z = (u - kp e - kd e') / ki at the unclipped samples either side of the first clipped
    stretch is the same, to what the one output interval at each edge (where the clip sets in and lets go) can add;
    a plain integrator would have added the integral of the error over the stretch, 0.01 rad s here."""
    peak, kp, kd, ki = 30.0, 300.0, 16.0, 1500.0
    case = link_case({"kp_Nm_rad": [kp], "kd_Nms_rad": [kd], "ki_Nm_rad_s": [ki], "peak_torque_Nm": [peak]},
                     window=0.1, final_deg=20.0, gravity=False, n=101)
    r = case.simulate()
    t = r.t_s
    u, sat = r.joints.drive_torque_Nm[:, 0], r.joints.saturated[:, 0]
    _, ref_dot, _ = case.make_trajectory().joint_motion(t)
    e = r.joints.tracking_error_rad[:, 0]
    e_dot = np.asarray(ref_dot, dtype=float).reshape(len(t)) - r.theta_dot_rad_s[:, 0]
    z = (u - kp * e - kd * e_dot) / ki                  # the integral, where the drive is not clipped
    first = int(np.argmax(sat))
    last = first + int(np.argmin(sat[first:])) - 1       # the first clipped stretch: samples first..last
    assert first > 0 and last - first > 20 and not sat[last + 1]
    assert np.all(u[first:last + 1] == peak)
    assert np.all(e[first:last + 1] > 0)                # ... with the error winding the integral up all along
    h = t[1] - t[0]
    edges = h * (abs(e[first - 1]) + abs(e[first]) + abs(e[last]) + abs(e[last + 1]))   # at most what the edges add
    plain = np.trapezoid(e[first - 1:last + 2], t[first - 1:last + 2])     # what a plain integrator would add
    held = z[last + 1] - z[first - 1]
    assert abs(held) <= edges
    assert edges < 0.1 * plain                          # the check can tell the two apart
