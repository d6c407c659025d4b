"""Settling windows (issue 24): ``[constraints] settle_time_s`` and ``settle_tolerance_m``, each against an
independent number:

1. a single flexible mode of known frequency and damping (a stiff link on a flexible joint whose motor side is
   prescribed: ``omega = sqrt(k / J)``, ``zeta = c / (2 sqrt(k J))``, J from the tube's geometry): the damping
   of the simulated decay by its logarithmic decrement, and the settling time reported against the last crossing
   of the tolerance by the closed-form free response and within the envelope estimate ``ln(A / tol) / (zeta
   omega)``;
2. the window's constraint history is ``1 - delta / tol``, zero exactly where the deviation is the tolerance,
   inactive before T + settle time, with its partials;
3. a window does not hide the motion's peak: the deviation's own limit still holds over the whole history, in
   the aggregated constraint and in what ``simulate`` reports;
4. the case keys: the simulated window follows from the settle time, bad input is one line.
"""
import dataclasses
import json
from pathlib import Path

import numpy as np
import openmdao.api as om
import pytest
from openmdao.utils.assert_utils import assert_check_partials
from scipy.optimize import brentq

import om_flexarm as fa
from om_flexarm.case import CaseError
from om_flexarm.case.document import case_from_dict
from om_flexarm.cli import main
from om_flexarm.components.constraint_histories import ConstraintHistories
from om_flexarm.constraints.histories import settle_start, settling

PAPER = Path(__file__).resolve().parents[1] / "cases" / "two_link_deploy.toml"
CHEAP = ["simulation.n_time_points=31"]

# ------------------------------------------------------------ 1. one flexible mode of known damping
L, D, WALL, RHO, TIP_MASS = 0.5, 0.08, 0.1, 2700.0, 1.0
K_JOINT, ZETA = 1000.0, 0.05
T_MOVE, N_T, WINDOW = 0.2, 101, 3.0


def link_inertia():
    """The tube's inertia about the joint, rho A L^3 / 3, plus the tip mass's m L^2."""
    area = np.pi / 4 * (D ** 2 - (D * (1 - 2 * WALL)) ** 2)
    return RHO * area * L ** 3 / 3 + TIP_MASS * L ** 2


OMEGA = np.sqrt(K_JOINT / link_inertia())
C_JOINT = 2 * ZETA * np.sqrt(K_JOINT * link_inertia())


def one_mode_case(tolerance=0.0, settle=0.0):
    """A stiff link (E = 1e13) on a flexible joint whose motor side follows a 20 degree move: after the move the
    link swings on the spring alone, one mode."""
    doc = {"name": "one_mode",
           "links": [{"length_m": L, "n_elements": 1, "youngs_modulus_Pa": 1e13, "density_kg_m3": RHO,
                      "wall_ratio": WALL, "outer_diameters_m": [D], "tip_mass_kg": TIP_MASS, "bending_modes": 1,
                      "axial_modes": 0, "basis": "clamped-free", "joint_stiffness_Nm_rad": K_JOINT,
                      "joint_damping_Nms_rad": C_JOINT}],
           "trajectory": {"kind": "joint_cycloidal", "duration_s": T_MOVE, "initial_joint_angles_deg": [0.0],
                          "final_joint_angles_deg": [20.0]},
           "simulation": {"driving": "prescribed", "integrator": "rk4", "max_step_s": 2e-4, "n_time_points": N_T,
                          "settle_time_s": WINDOW},
           "constraints": {"settle_time_s": settle, "settle_tolerance_m": tolerance},
           "design": {"upper_m": 0.2}}
    return case_from_dict(doc, "<one mode>")


@pytest.fixture(scope="module")
def one_mode():
    case = one_mode_case()
    return case, case.simulate()


def free_response(response):
    """The closed-form free response after T from the simulated state at T: the link angle's error
    e^(-sigma tau) (a cos(omega_d tau) + b sin(omega_d tau)) and the end effector's distance from its target,
    2 L |sin(error / 2)| (the link rigid)."""
    i = int(np.argmin(np.abs(response.t_s - T_MOVE)))
    assert abs(response.t_s[i] - T_MOVE) < 1e-12
    a = response.theta_rad[i, 0] - np.radians(20.0)
    sigma, wd = ZETA * OMEGA, OMEGA * np.sqrt(1 - ZETA ** 2)
    b = (response.theta_dot_rad_s[i, 0] + sigma * a) / wd

    def error(tau):
        return 2 * L * np.abs(np.sin(0.5 * np.exp(-sigma * tau) * (a * np.cos(wd * tau) + b * np.sin(wd * tau))))
    return error, L * np.hypot(a, b)


def test_one_mode_decays_at_its_known_damping(one_mode):
    """The logarithmic decrement of the simulated decay over ten periods gives zeta = c / (2 sqrt(k J))."""
    case, r = one_mode
    after = r.t_s > T_MOVE
    t, x = r.t_s[after], (r.theta_rad[after, 0] - np.radians(20.0))
    peaks = [i for i in range(1, len(x) - 1) if x[i] > x[i - 1] and x[i] >= x[i + 1]]
    # each peak refined by the parabola through its three samples
    values = []
    for i in peaks[:11]:
        y0, y1, y2 = x[i - 1], x[i], x[i + 1]
        values.append(y1 - 0.125 * (y2 - y0) ** 2 / (y2 - 2 * y1 + y0))
    delta = np.log(values[0] / values[10]) / 10
    assert delta / np.sqrt(4 * np.pi ** 2 + delta ** 2) == pytest.approx(ZETA, rel=2e-3)
    error, _ = free_response(r)
    np.testing.assert_allclose(r.deviation_m[after], error(t - T_MOVE), rtol=0, atol=2e-3 * np.max(r.deviation_m[after]))


def test_settling_time_against_the_closed_form_decay_and_its_envelope(one_mode):
    case, r = one_mode
    error, amplitude = free_response(r)
    sigma, wd = ZETA * OMEGA, OMEGA * np.sqrt(1 - ZETA ** 2)
    # a tolerance between two successive peaks of the closed-form error, so that the last crossing is on a flank
    tau = np.linspace(0.0, WINDOW, 300001)
    e = error(tau)
    peak_idx = np.nonzero((e[1:-1] > e[:-2]) & (e[1:-1] >= e[2:]))[0] + 1
    n = 12
    tolerance = float(np.sqrt(e[peak_idx[n]] * e[peak_idx[n + 1]]))
    last = int(np.nonzero(e > tolerance)[0][-1])
    exact = brentq(lambda s: error(s) - tolerance, tau[last], tau[last + 1], xtol=1e-12)
    report = settling(r.t_s, r.deviation_m, T_MOVE, 0.0, tolerance)
    assert report["settling_time_s"] == pytest.approx(exact, abs=1e-3)       # 1e-3 s: 1/130 of a period
    # and within half a damped period before the envelope's estimate ln(A / tol) / (zeta omega)
    envelope = np.log(amplitude / tolerance) / sigma
    assert envelope - np.pi / wd - 1e-3 <= report["settling_time_s"] <= envelope + 1e-3
    # the same through the case: simulate's report with the tolerance as a case key
    tol_case = one_mode_case(tolerance=tolerance, settle=0.5)
    out = fa.problem.run.settling_report(tol_case, r)
    assert out["settling_time_s"] == report["settling_time_s"]
    assert out["residual_amplitude_m"] == pytest.approx(np.max(r.deviation_m[r.t_s >= T_MOVE + 0.5 - 1e-9]))
    assert out["residual_amplitude_m"] > tolerance         # the requirement of 0.5 s is not met: it settles later
    assert exact > 0.5
    # a tolerance below the last sample's error: not settled within the window; above every error after T: at once
    assert settling(r.t_s, r.deviation_m, T_MOVE, 0.0, 0.5 * r.deviation_m[-1])["settling_time_s"] is None
    after = r.t_s >= T_MOVE
    assert settling(r.t_s, r.deviation_m, T_MOVE, 0.0, 1.01 * np.max(r.deviation_m[after]))["settling_time_s"] == 0.0


# ------------------------------------------------------------ 2. the window's constraint history
def test_the_settle_row_is_zero_exactly_where_the_tolerance_is_hit(one_mode):
    case, r = one_mode
    t, dev = r.t_s[::20], r.deviation_m[::20]              # every 20th sample: 81, enough for the row's logic
    start = settle_start(t, T_MOVE, 0.5)
    assert t[start] >= T_MOVE + 0.5 - 1e-12 and t[start - 1] < T_MOVE + 0.5
    k = start + 7                                    # a sample in the window; its deviation is the tolerance
    tolerance = float(dev[k])
    n_t = len(t)
    prob = om.Problem()
    prob.model.add_subsystem("h", ConstraintHistories(n_time_points=n_t, stress_labels=("p",),
                                                      allowable_stress_Pa=75e6, max_deviation_m=0.1,
                                                      settle_tolerance_m=tolerance, settle_start=start),
                             promotes=["*"])
    prob.setup()
    prob.set_val("deviation", dev)
    prob.set_val("stress", np.zeros((n_t, 1)))
    prob.run_model()
    row = prob.get_val("g")[-1]
    assert prob.model.h.labels[-1].startswith("settle")
    assert row[k] == pytest.approx(0.0, abs=1e-14)
    np.testing.assert_array_equal(row[:start], 1.0)                         # no constraint before T + settle
    window = np.arange(start, n_t)
    np.testing.assert_allclose(row[window], 1.0 - dev[window] / tolerance, rtol=0, atol=1e-14)
    assert np.any(row[window] < 0) and np.all((row[window] < 0) == (dev[window] > tolerance))
    # the map is linear: central differences are exact to round-off
    assert_check_partials(prob.check_partials(method="fd", form="central", out_stream=None), atol=1e-6, rtol=1e-6)


# ------------------------------------------------------------ 3. the window does not hide the motion's peak
@pytest.fixture(scope="module")
def paper_plain():
    return fa.load_case(PAPER, CHEAP).simulate()


def test_a_window_does_not_hide_a_larger_peak_during_the_motion(paper_plain):
    """A loose settling tolerance met with room to spare and a deviation limit below the motion's peak: the
    aggregated constraint is the deviation's, violated, and simulate reports the motion's peak."""
    peak = float(np.max(paper_plain.deviation_m))          # the motion alone, simulated without a window
    loose = ["constraints.settle_time_s=0.05", "constraints.settle_tolerance_m=0.01",
             f"constraints.max_deviation_m={0.5 * peak}"]
    case = fa.load_case(PAPER, CHEAP + loose)
    prob = fa.build_problem(case, "mcc")
    prob.run_model()
    t = prob.get_val("simulation.t")
    assert t[-1] == pytest.approx(case.duration_s + 0.1, abs=case.duration_s / 30)    # 2 x settle simulated
    g = prob.get_val("histories.g")
    labels = prob.model.histories.labels
    assert labels[-1].startswith("settle") and labels.index("deviation") < len(labels) - 1
    assert np.min(g[-1]) > 0.8                                                     # the window: far within
    g_min = prob.get_val("aggregate.g_min")                 # per history: the deviation's is the smallest
    assert np.min(g_min) == g_min[labels.index("deviation")] == pytest.approx(1.0 - peak / (0.5 * peak), abs=1e-9)
    r = case.simulate()
    report = fa.problem.run.settling_report(case, r)
    assert report["max_deviation_in_motion_m"] == pytest.approx(peak, rel=1e-9)
    assert r.max_deviation_m >= peak
    # and the other way round: a tight tolerance violates the constraint through the window's row
    tight = fa.load_case(PAPER, CHEAP + ["constraints.settle_time_s=0.05", "constraints.settle_tolerance_m=1e-5"])
    prob = fa.build_problem(tight, "mcc")
    prob.run_model()
    g = prob.get_val("histories.g")
    dev = prob.get_val("recovery.deviation")
    start = settle_start(prob.get_val("simulation.t"), tight.duration_s, 0.05)
    g_min = prob.get_val("aggregate.g_min")
    assert np.min(g_min) == g_min[-1] == pytest.approx(1.0 - np.max(dev[start:]) / 1e-5, rel=1e-12)
    assert np.argmin(np.min(g, axis=1)) == len(g) - 1


def test_simulate_reports_the_settling_in_text_and_json(capsys):
    argv = ["simulate", str(PAPER), "--set", *CHEAP, "--set", "constraints.settle_time_s=0.05", "--set",
            "constraints.settle_tolerance_m=2e-3"]
    assert main(argv + ["--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    case = fa.load_case(PAPER, CHEAP + ["constraints.settle_time_s=0.05", "constraints.settle_tolerance_m=2e-3"])
    r = case.simulate()
    motion = r.t_s <= case.duration_s + 1e-12
    assert out["max_deviation_in_motion_m"] == pytest.approx(float(np.max(r.deviation_m[motion])), rel=1e-12)
    after = r.t_s >= case.duration_s + 0.05 - 1e-9
    assert out["residual_amplitude_m"] == pytest.approx(float(np.max(r.deviation_m[after])), rel=1e-12)
    assert out["settling_time_s"] == 0.0        # the vertical case's sag and vibration stay below 2 mm after T
    assert out["max_deviation_m"] == pytest.approx(float(np.max(r.deviation_m)))
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "settling" in text and "settles within 2 mm" in text


# ------------------------------------------------------------ 4. the case keys
def test_the_simulated_window_follows_from_the_settle_time():
    auto = fa.load_case(PAPER, CHEAP + ["constraints.settle_time_s=0.05", "constraints.settle_tolerance_m=1e-3"])
    assert auto.simulation.settle_time_s == pytest.approx(0.1)
    given = fa.load_case(PAPER, CHEAP + ["constraints.settle_time_s=0.05", "constraints.settle_tolerance_m=1e-3",
                                         "simulation.settle_time_s=0.3"])
    assert given.simulation.settle_time_s == pytest.approx(0.3)
    plain = fa.load_case(PAPER, CHEAP)
    assert plain.constraints.settling is False and plain.simulation.settle_time_s == 0.0


@pytest.mark.parametrize("overrides, message", [
    (["constraints.settle_time_s=0.05"], "constraints.settle_tolerance_m: expected a tolerance > 0"),
    (["constraints.settle_time_s=0.05", "constraints.settle_tolerance_m=1e-3", "simulation.settle_time_s=0.02"],
     "simulation.settle_time_s: expected more than constraints.settle_time_s"),
    (["constraints.settle_tolerance_m=1e-3"], "simulation.settle_time_s: expected more than"),
    (["constraints.settle_tolerance_m=-1"], "constraints.settle_tolerance_m: expected a number with 0 <= value"),
])
def test_bad_settling_keys_are_one_line(overrides, message):
    with pytest.raises(CaseError) as err:
        fa.load_case(PAPER, overrides)
    assert message in str(err.value) and "\n" not in str(err.value)


def test_the_spatial_kind_gets_the_same_settling_row():
    """The spatial chain's histories are the same component: the settling row and its window's first sample
    (set up only; the spatial simulation is the same deviation history, docs/settling.md)."""
    case = fa.load_case(PAPER.parent / "two_link_deploy_spatial.toml",
                        ["simulation.n_time_points=21", "constraints.settle_time_s=0.02",
                         "constraints.settle_tolerance_m=1e-3"])
    assert case.simulation.settle_time_s == pytest.approx(0.04)
    prob = fa.build_problem(case, "mcc")
    prob.setup()
    hist = prob.model.histories
    t = case.time_grid_s
    h = case.duration_s / 20
    assert len(t) == 21 + 2 and hist.labels[-1].startswith("settle")
    assert hist.options["settle_start"] == int(np.argmax(t >= case.duration_s + 0.02 - 1e-9 * h)) == 21


def test_a_hand_built_case_without_a_window_is_refused_in_one_line():
    case = fa.load_case(PAPER, CHEAP)
    bare = dataclasses.replace(case, constraints=dataclasses.replace(case.constraints, settle_time_s=0.05,
                                                                     settle_tolerance_m=1e-3))
    with pytest.raises(ValueError) as err:
        fa.build_problem(bare, "mcc").setup()
    assert "simulation.settle_time_s: expected a window after the motion longer than" in str(err.value)
    assert "\n" not in str(err.value)


# ------------------------------------------------------------ 5. the optimum's window (optimize's result)
CLOSED_LOOP = PAPER.parent / "two_link_deploy_closed_loop.toml"


def test_optimize_reports_the_settling_of_its_optimum(capsys, monkeypatch):
    """`optimize` reports the keys `simulate` reports, at its final design on the fine-grid check: the residual
    amplitude and the peak during the motion against an independent simulation of that design on the finer grid,
    the settling time as the last time the deviation is above the tolerance (the samples on either side of it);
    the text names them; a result without a window has none of the keys."""
    import om_flexarm.cli as cli
    sets = ["simulation.n_time_points=51", "design.gains='fixed'"]
    case = fa.load_case(CLOSED_LOOP, sets)
    result = fa.run_problem(fa.build_problem(case, maxiter=1))      # one SLSQP iteration: a design, not an optimum
    out = result.to_dict()
    c = case.constraints
    T = case.duration_s
    fine = case.with_motion_points(10 * 50 + 1)
    r = fine.simulate(np.array(out["diameters_mm"]) * 1e-3)
    t, dev = r.t_s, r.deviation_m
    assert out["post_motion_window_s"] == pytest.approx(t[-1] - T, rel=1e-12) == pytest.approx(0.2, rel=1e-9)
    assert out["max_deviation_in_motion_m"] == pytest.approx(np.max(dev[t <= T + 1e-12]), rel=1e-9)
    assert out["residual_amplitude_m"] == pytest.approx(np.max(dev[t >= T + c.settle_time_s - 1e-12]), rel=1e-9)
    assert out["settle_tolerance_m"] == c.settle_tolerance_m
    ts = out["settling_time_s"]
    assert 0.0 < ts < 0.2           # this design settles inside the window, after T (not at once)
    h = t[1] - t[0]
    assert np.all(dev[t > T + ts + 1e-12] <= c.settle_tolerance_m)          # within it after the settling time
    assert np.any(dev[(t >= T + ts - h) & (t <= T + ts + 1e-12)] > c.settle_tolerance_m)   # outside just before
    # the command's JSON and text of this result (its run replaced by the one above)
    monkeypatch.setattr(cli, "run_problem", lambda prob: result)
    argv = ["optimize", str(CLOSED_LOOP), "--quiet"] + [a for s in sets for a in ("--set", s)]
    main(argv + ["--json"])
    printed = json.loads(capsys.readouterr().out)
    assert {k: printed[k] for k in ("settling_time_s", "residual_amplitude_m", "post_motion_window_s",
                                    "max_deviation_in_motion_m", "settle_tolerance_m")} == {
        k: out[k] for k in ("settling_time_s", "residual_amplitude_m", "post_motion_window_s",
                            "max_deviation_in_motion_m", "settle_tolerance_m")}
    main(argv)
    text = capsys.readouterr().out
    assert f"settles within 1.5 mm {ts:.4f} s after T (required: 0.1 s)" in text
    assert f"residual {out['residual_amplitude_m'] * 1e3:.4f} mm after T + 0.1 s" in text
    bare = dataclasses.replace(result, post_motion_window_s=None, settle_tolerance_m=None).to_dict()
    assert not {"settling_time_s", "residual_amplitude_m", "post_motion_window_s", "settle_tolerance_m",
                "max_deviation_in_motion_m"} & set(bare)


def test_the_worst_settling_of_several_tasks():
    """[[tasks]]: the largest peak and residual, the shortest window, the longest settling time, None if one task
    has not settled; each task's report kept."""
    from om_flexarm.problem.run import worst_settling
    a = {"max_deviation_in_motion_m": 2e-3, "residual_amplitude_m": 1e-3, "post_motion_window_s": 0.2,
         "settle_tolerance_m": 1.5e-3, "settling_time_s": 0.05}
    b = {"max_deviation_in_motion_m": 1e-3, "residual_amplitude_m": 1.4e-3, "post_motion_window_s": 0.3,
         "settle_tolerance_m": 1.5e-3, "settling_time_s": 0.08}
    out = worst_settling({"a": a, "b": b})
    assert (out["max_deviation_in_motion_m"], out["residual_amplitude_m"], out["post_motion_window_s"],
            out["settling_time_s"]) == (2e-3, 1.4e-3, 0.2, 0.08)
    assert out["task_settling"] == {"a": a, "b": b}
    assert worst_settling({"a": a, "b": {**b, "settling_time_s": None}})["settling_time_s"] is None
    assert "settling_time_s" not in worst_settling({"a": {k: v for k, v in a.items() if "settl" not in k}})
    assert worst_settling({}) == {}
