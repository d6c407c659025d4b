"""Determinism: the same case gives bitwise the same numbers, within one process and across processes."""
import subprocess
import sys

import numpy as np

import om_flexarm as fa

DIGEST = """
import hashlib, sys, numpy as np, om_flexarm as fa
case = fa.load_case(sys.argv[1])
r = fa.simulate(case, [0.046, 0.038, 0.032, 0.023])
h = hashlib.sha256()
for a in (r.theta_rad, r.eta, r.deviation_m, r.stress_Pa, r.torques_Nm):
    h.update(np.ascontiguousarray(a).tobytes())
prob = fa.build_problem(case, "mcc", recorder=None, maxiter=3)
res = fa.run_problem(prob)
h.update(np.array(res.diameters_mm + [res.weight_N, res.constraint_min]).tobytes())
print(h.hexdigest())
"""


def _digest(case_path, cwd):
    run = subprocess.run([sys.executable, "-c", DIGEST, str(case_path)], capture_output=True, text=True, cwd=cwd)
    assert run.returncode == 0, run.stderr
    return run.stdout.split()[-1]


def test_same_numbers_within_one_process(horizontal_case):
    case = horizontal_case
    a, b = fa.simulate(case), fa.simulate(case)
    for name in ("theta_rad", "eta", "deviation_m", "stress_Pa", "torques_Nm", "end_effector_m"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_same_numbers_across_processes(horizontal_case_path, tmp_path):
    """A short optimisation too: its designs depend on every finite difference being reproducible."""
    first, second = _digest(horizontal_case_path, tmp_path), _digest(horizontal_case_path, tmp_path)
    assert len(first) == 64 and first == second
