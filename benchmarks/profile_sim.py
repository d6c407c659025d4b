"""Profiles (pyinstrument) of one simulation of the paper case: compiled kernel and the numpy reference.

    python benchmarks/profile_sim.py [--quick]

Writes benchmarks/profile_compiled.txt and benchmarks/profile_numpy.txt (full text trees) and returns
the top lines for docs/performance.md.  The compiled path is profiled over several simulations after a
warm-up (the numba compile is excluded); the numpy path over one.
"""
from __future__ import annotations

import argparse
from pathlib import Path

HERE = Path(__file__).resolve().parent
CASE = HERE.parent / "cases" / "two_link_deploy.toml"


def profile(kernel: str, n: int, interval: float):
    from pyinstrument import Profiler
    import om_flexarm as of
    # rk4 at 0.1 ms, the integrator both kernels run (the case file's esdirk4 is compiled only)
    case = of.load_case(CASE, ['simulation.integrator="rk4"', "simulation.max_step_s=1e-4",
                               f'simulation.kernel="{kernel}"'])
    of.simulate(case)
    p = Profiler(interval=interval)
    p.start()
    for _ in range(n):
        of.simulate(case)
    p.stop()
    return p.output_text(unicode=False, color=False, show_all=False), p.last_session.duration / n, \
        p.last_session.cpu_time / n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    out = {}
    for kernel, n, interval in (("compiled", 10 if args.quick else 40, 2e-4), ("numpy", 1, 1e-3)):
        text, wall, cpu = profile(kernel, n, interval)
        (HERE / f"profile_{kernel}.txt").write_text(text)
        lines = [l for l in text.splitlines() if l.strip() and not l.lstrip().startswith(("_", "/", "Recorded"))]
        start = next(i for i, l in enumerate(lines) if "<module>" in l or "main" in l or "profile" in l)
        out[kernel] = dict(simulations=n, wall_per_sim_s=wall, cpu_per_sim_s=cpu,
                           top="\n".join(lines[start:start + 28]))
        print(f"[profile] {kernel}: {wall * 1e3:.1f} ms/simulation wall, {cpu * 1e3:.1f} ms cpu", flush=True)
    return out


if __name__ == "__main__":
    main()
