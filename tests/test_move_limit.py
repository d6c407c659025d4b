"""The move limit of SLSQP (om_flexarm.problem.move_limit) on cheap problems: every step is bounded, the box
follows the iterate, the optimum is the unlimited one, and OpenMDAO's driver takes it for SLSQP."""
from __future__ import annotations

import pickle

import numpy as np
import openmdao.api as om
import pytest
from scipy.optimize import minimize

import om_flexarm as fa
from om_flexarm.problem.move_limit import DEFAULT_MOVE_LIMIT, MoveLimitedSLSQP, move_limit_room, move_limit_rows


def _far_quadratic(x):
    """(x - 10)^2 in each variable: from x = 1 unlimited SLSQP's first step (-gradient) is 18 long."""
    return float(np.sum((x - 10.0) ** 2)), 2.0 * (x - 10.0)


def _steps(method, x0, **kw):
    path = [np.array(x0, dtype=float)]
    res = minimize(lambda x: _far_quadratic(x)[0], x0, jac=lambda x: _far_quadratic(x)[1], method=method,
                   callback=lambda xk: path.append(np.array(xk)), **kw)
    return res, np.array(path)


def test_rows_hold_the_room_and_a_unit_jacobian():
    rows = move_limit_rows(3, 0.2)
    x = np.array([2.0, -0.5, 0.01])
    np.testing.assert_allclose(rows["fun"](x), [0.4, 0.1, 0.02, 0.4, 0.1, 0.02])   # 0.2 max(|x|, 0.1), twice
    np.testing.assert_array_equal(rows["jac"](x), np.vstack([np.eye(3), -np.eye(3)]))
    np.testing.assert_allclose(move_limit_room([5.0], 0.1), [0.5])


def test_every_step_is_bounded_and_the_box_follows_the_iterate():
    x0 = np.array([1.0, 2.0])
    bounds = [(0.1, 100.0)] * 2
    free, free_path = _steps("SLSQP", x0, bounds=bounds)
    assert np.max(np.abs(free_path[1] - free_path[0])) > 10.0          # unlimited: one long first step
    limited, path = _steps(MoveLimitedSLSQP(0.2), x0, bounds=bounds, tol=1e-10)
    assert limited.success
    steps = np.abs(np.diff(path, axis=0))
    assert np.all(steps <= 0.2 * np.abs(path[:-1]) * (1 + 1e-9) + 1e-12)   # |s_i| <= 0.2 |x_i| at every step
    np.testing.assert_allclose(limited.x, [10.0, 10.0], rtol=1e-6)   # the unlimited optimum, far outside x0's box
    # 1 -> 10 by at most x1.2 per step takes at least ln(10)/ln(1.2) = 12.6 steps: the box moved every time
    assert limited.nit >= 13 and np.any(np.isclose(steps[:, 0], 0.2 * path[:-1, 0]))


def test_constrained_optimum_unchanged():
    """min x0 + x1 subject to x0 x1 >= 4: the same optimum with and without the limit."""
    cons = [{"type": "ineq", "fun": lambda x: x[0] * x[1] - 4.0, "jac": lambda x: np.array([x[1], x[0]])}]
    f, g = (lambda x: x[0] + x[1]), (lambda x: np.ones(2))
    free = minimize(f, [8.0, 0.6], jac=g, method="SLSQP", constraints=cons, bounds=[(0.1, 50)] * 2, tol=1e-10)
    limited = minimize(f, [8.0, 0.6], jac=g, method=MoveLimitedSLSQP(0.1), constraints=cons,
                       bounds=[(0.1, 50)] * 2, tol=1e-10)
    assert free.success and limited.success
    np.testing.assert_allclose(limited.x, [2.0, 2.0], rtol=1e-6)
    np.testing.assert_allclose(limited.x, free.x, rtol=1e-6)


def test_openmdao_driver_takes_it_for_slsqp():
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("c", om.ExecComp(["f = (x - 10.0)**2 + (y - 3.0)**2", "g = x + y"]), promotes=["*"])
    prob.model.add_design_var("x", lower=0.1, upper=100.0)
    prob.model.add_design_var("y", lower=0.1, upper=100.0)
    prob.model.add_objective("f")
    prob.model.add_constraint("g", upper=12.0)
    prob.driver = om.ScipyOptimizeDriver(optimizer=MoveLimitedSLSQP(0.2), tol=1e-9, maxiter=200, disp=False)
    assert prob.driver.options["optimizer"] == "SLSQP" and prob.driver._get_name() == "ScipyOptimize_SLSQP"
    prob.setup()
    prob.set_val("x", 1.0)
    prob.set_val("y", 1.0)
    assert prob.run_driver().success
    # the constrained optimum x + y = 12 nearest (10, 3): (9.5, 2.5), reached by steps of at most 20 %
    np.testing.assert_allclose([prob.get_val("x")[0], prob.get_val("y")[0]], [9.5, 2.5], rtol=1e-4)
    assert prob.driver._scipy_optimize_result.nit >= 13


def test_pickles_with_its_fraction():
    opt = pickle.loads(pickle.dumps(MoveLimitedSLSQP(0.3)))
    assert opt == "SLSQP" and opt.fraction == 0.3 and callable(opt)


@pytest.mark.parametrize("bad", [0, -0.1, float("nan"), "0.2", True])
def test_bad_move_limit_is_refused(paper_case, bad):
    with pytest.raises(ValueError, match="move_limit"):
        fa.build_problem(paper_case, move_limit=bad)


@pytest.mark.parametrize("bad", [-1, 1.5, True, "3"])
def test_bad_confirm_restarts_is_refused(paper_case, bad):
    with pytest.raises(ValueError, match="confirm_restarts"):
        fa.build_problem(paper_case, confirm_restarts=bad)
    with pytest.raises(ValueError, match="confirm_restarts"):
        fa.build_problem(paper_case, move_limit=None, confirm_restarts=bad)


def test_build_problem_default_and_old_behaviour(paper_case):
    default = fa.build_problem(paper_case)
    assert isinstance(default.driver.options["optimizer"], MoveLimitedSLSQP)
    assert default.driver.options["optimizer"].fraction == DEFAULT_MOVE_LIMIT == 0.2
    assert default.driver.options["optimizer"].confirm == 3
    old = fa.build_problem(paper_case, move_limit=None)
    assert type(old.driver.options["optimizer"]) is str and old.driver.options["optimizer"] == "SLSQP"


class _Scripted:
    """Stands in for scipy's SLSQP: each run returns the next scripted (x, f, success); records the starts."""

    def __init__(self, script):
        self.script, self.starts = list(script), []

    def __call__(self, fun, x0, **kw):
        from scipy.optimize import OptimizeResult
        self.starts.append(float(np.ravel(x0)[0]))
        x, f, ok = self.script.pop(0)
        fun(np.array([x]))
        return OptimizeResult(x=np.array([x]), fun=f, success=ok, status=0 if ok else 8, nit=4, nfev=5, njev=4,
                              message="Optimization terminated successfully" if ok else "Positive directional "
                              "derivative for linesearch")


def _confirm(monkeypatch, script, confirm=3):
    import om_flexarm.problem.move_limit as ml
    fake = _Scripted(script)
    monkeypatch.setattr(ml, "minimize", fake)
    evaluated = []
    res = MoveLimitedSLSQP(0.2, confirm)(lambda x: evaluated.append(float(x[0])) or 0.0, np.array([5.0]),
                                         bounds=[(0.1, 10.0)], tol=1e-6, maxiter=100)
    return res, fake.starts, evaluated


def test_a_false_success_is_restarted_until_a_restart_stays(monkeypatch):
    # run 1 "converges" at f = 2 (SLSQP's small-change test far from the optimum), the restart finds f = 1,
    # the next restart stays there: the result is the confirmed f = 1, after three runs
    res, starts, _ = _confirm(monkeypatch, [(3.0, 2.0, True), (1.0, 1.0, True), (1.0, 1.0 + 1e-7, True)])
    assert res.success and res.fun == pytest.approx(1.0, abs=1e-6) and res.runs == 3 and res.nit == 12
    assert starts == [5.0, 3.0, 1.0]                      # each restart starts where the previous run ended
    assert "confirmed by a restart" in res.message


def test_unconfirmed_success_is_reported_as_a_failure(monkeypatch):
    res, _, _ = _confirm(monkeypatch, [(4.0, 4.0, True), (3.0, 3.0, True), (2.0, 2.0, True), (1.0, 1.0, True)])
    assert not res.success and "not confirmed" in res.message and res.runs == 4


def test_a_restart_that_leaves_and_fails_refutes_the_success(monkeypatch):
    res, _, evaluated = _confirm(monkeypatch, [(2.0, 1.0, True), (2.5, 0.5, False)])
    assert not res.success and "not confirmed" in res.message and res.x[0] == 2.0
    assert evaluated[-1] == 2.0                           # the model re-evaluated at the design returned


def test_a_restart_that_stays_confirms_even_if_it_fails(monkeypatch):
    """A restart from an optimum may end on a failed line search (a kink): it did not move, that confirms."""
    res, _, evaluated = _confirm(monkeypatch, [(2.0, 1.0, True), (2.0 + 1e-9, 1.0 + 1e-9, False)])
    assert res.success and res.x[0] == 2.0 and evaluated[-1] == 2.0


def test_no_restart_without_confirm_and_after_a_failure(monkeypatch):
    res, starts, _ = _confirm(monkeypatch, [(2.0, 1.0, True)], confirm=0)
    assert res.success and starts == [5.0]
    res, starts, _ = _confirm(monkeypatch, [(2.0, 1.0, False)])
    assert not res.success and starts == [5.0]


def test_a_crawl_is_recognised_by_little_progress_and_backtracking():
    from om_flexarm.problem.move_limit import CRAWL_WINDOW, _crawling
    crawl = [(32.0 - 0.012 * k, 4 * k) for k in range(CRAWL_WINDOW + 1)]      # 0.4 % in 10 iterations, 4 evals each
    assert _crawling(crawl)
    assert not _crawling([(f, k) for k, (f, _) in enumerate(crawl)])           # full steps: a slow final approach
    assert not _crawling([(32.0 - 0.2 * k, 4 * k) for k in range(CRAWL_WINDOW + 1)])   # 6 %: progress
    zigzag = [(16.86 + 0.001 * (k % 2), 4 * k) for k in range(CRAWL_WINDOW + 1)]        # MCC at a kink
    assert not _crawling(zigzag)
    assert not _crawling([(21.5 + k, 4 * k) for k in range(CRAWL_WINDOW + 1)])          # back to feasibility


def test_a_crawling_run_is_restarted_and_reaches_the_optimum():
    """The T = 0.3 s motion with KS-50 (docs/convergence.md): the first SLSQP run crawled for 40 iterations at
    32 N and stopped falsely at 28.9 N, its restart ran out of iterations (100, not converged).  With the crawl
    restart it converges, to the optimum that plain SLSQP reaches with rk4 at 0.1 ms by another path (25.2027 N)."""
    case = fa.load_case("cases/two_link_deploy.toml", ["trajectory.duration_s=0.3"])
    r = fa.run_problem(fa.build_problem(case, "ks", rho=50.0, recorder=None))
    assert r.success and r.iterations < 100                # within the iteration limit (measured 77)
    assert r.weight_N == pytest.approx(25.2027, rel=5e-4)
