"""Convergence you can count on (issue 14): critical points, adaptive KS and KS-50 converge on the paper's case at
N_t = 101, 151, 201 and 501 with the default optimiser (SLSQP with the move limit and confirming restarts), and
their optima are feasible on the 10x finer grid.  Plain SLSQP sent critical points at N_t = 101 and 151 to the
5 mm bounds (39-43 N, outside the model's range); benchmarks/convergence_study.py has the whole matrix.

With FD partials (about 20 s on the cases' esdirk4, in the default suite) and with exact derivatives (``-m slow``).
"""
from __future__ import annotations

import pytest

import om_flexarm as fa

N_TS = (101, 151, 201, 501)
AGGREGATIONS = ("critical-points", "ks-adaptive", "ks")
# Fine-grid feasibility: 0.1 um of the 1 mm deviation allowance, for every aggregation at every N_t; critical
# points meet it at N_t = 101 and 151 too since they locate the peaks on the dense grid (1 ms; on the N_t samples
# alone, 5 and 3.3 ms apart, they missed the peak by 0.6 and 0.2 um: docs/convergence.md)
FINE_TOL = 1e-4
START_WEIGHT_N = 22.47      # the paper's 50 mm start (section 4); every optimum is lighter


# FD partials in the default suite; exact derivatives under -m slow (the same matrix, about 16 s more)
@pytest.fixture(scope="module", params=["fd-partials", pytest.param("exact", marks=pytest.mark.slow)])
def results(request, paper_case_path):
    out = {}
    for aggregation in AGGREGATIONS:
        for n_t in N_TS:
            case = fa.load_case(paper_case_path, [f"simulation.n_time_points={n_t}"])
            out[aggregation, n_t] = fa.run_problem(fa.build_problem(case, aggregation, derivatives=request.param))
    return out


@pytest.mark.parametrize("aggregation", AGGREGATIONS)
def test_converges_and_is_feasible_on_the_fine_grid_at_every_n_t(results, aggregation):
    for n_t in N_TS:
        r = results[aggregation, n_t]
        assert r.success, (aggregation, n_t, r.message)
        assert r.exit_status == "SUCCESS"
        assert r.fine_constraint_min >= -FINE_TOL, (aggregation, n_t, r.fine_constraint_min)
        assert r.weight_N < START_WEIGHT_N                     # not the 39-43 N stop at the 5 mm bounds
        assert min(r.diameters_mm) > 20.0                      # ... nor anywhere near those bounds
        assert r.iterations <= 60, (aggregation, n_t, r.iterations)


def test_the_aggregations_agree_where_they_should(results):
    """Critical points and adaptive KS (matched to 1e-3) describe the same constraint: one optimum, to 0.1 %, at
    every N_t; KS-50 is conservative (heavier, strictly feasible on the fine grid)."""
    cp = [results["critical-points", n_t].weight_N for n_t in N_TS]
    assert max(cp) / min(cp) - 1 < 1e-3                        # the critical-point optimum does not depend on N_t
    for n_t in N_TS:
        w_cp = results["critical-points", n_t].weight_N
        assert abs(results["ks-adaptive", n_t].weight_N / w_cp - 1) < 1e-3
        assert results["ks", n_t].weight_N > w_cp
        assert results["ks", n_t].fine_constraint_min > 0
