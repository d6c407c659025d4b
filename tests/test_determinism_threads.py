"""The promise: the numbers do not depend on the BLAS thread count.  A short KS optimisation (through
run_problem, which runs BLAS single-threaded, om_flexarm.model.threads) and a simulation give bitwise the
same results in subprocesses with OPENBLAS_NUM_THREADS=1 and =2 (before, the last digits of every KS
result changed)."""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = """
import contextlib, hashlib, io, warnings
import numpy as np
import om_flexarm as fa
case = fa.load_case("cases/two_link_deploy.toml")
r = fa.simulate(case)
h = hashlib.sha256(np.ascontiguousarray(r.stress_Pa).tobytes() + np.ascontiguousarray(r.deviation_m).tobytes())
prob = fa.build_problem(case, "ks", rho=50.0, maxiter=10)
with contextlib.redirect_stdout(io.StringIO()):
    res = fa.run_problem(prob)
print(h.hexdigest(), repr(res.weight_N), [repr(d) for d in res.diameters_mm], res.iterations)
"""


def _run(threads: int) -> str:
    env = {**os.environ, "OPENBLAS_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads),
           "PYTHONPATH": str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout.strip().splitlines()[-1]


def test_results_are_bitwise_equal_for_one_and_two_blas_threads():
    assert _run(1) == _run(2)
