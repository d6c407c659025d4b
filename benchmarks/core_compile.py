"""What a command compiles, cold: every numba compilation of one ``om-flexarm`` command, with its time.

    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/core_compile.py simulate cases/scara_pick.toml
    NUMBA_CACHE_DIR=$(mktemp -d) python benchmarks/core_compile.py optimize cases/two_link_deploy.toml --aggregation ks-adaptive

runs the command in this process under a listener of numba's ``numba:compile`` event (one event per real
compilation, nested when a function compiles its callees) and prints, per compiled function and signature,
its inclusive and own (less the nested compilations) wall and thread CPU seconds, the most expensive first,
then the totals (om_flexarm's functions and numba's own helpers apart), the process's CPU time and every
om_flexarm function compiled for more than one signature (a duplicate specialisation: another array type, or
a literal argument).  ``--json FILE`` also writes the table, each row with its parent compilation.
"""
from __future__ import annotations

import json
import runpy
import sys
import time


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    out_json = None
    if "--json" in argv:
        i = argv.index("--json")
        out_json = argv[i + 1]
        del argv[i:i + 2]
    from numba.core import event

    stack = []          # [name, wall0, cpu0, child_wall, child_cpu]
    rows = []

    class Listener(event.Listener):
        def on_start(self, ev):
            data = ev.data or {}
            disp = data.get("dispatcher")
            fn = getattr(disp, "py_func", None)
            name = (f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', '?')}" if fn is not None
                    else repr(disp)[:60])
            args = data.get("args")
            sig = ", ".join(str(a)[:40] for a in (args or ()))
            stack.append([name, sig, time.perf_counter(), time.thread_time(), 0.0, 0.0])

        def on_end(self, ev):
            name, sig, w0, c0, cw, cc = stack.pop()
            w, c = time.perf_counter() - w0, time.thread_time() - c0
            rows.append({"name": name, "signature": sig, "wall_s": w, "cpu_s": c, "own_wall_s": w - cw,
                         "own_cpu_s": c - cc, "depth": len(stack),
                         "parent": stack[-1][0] if stack else None})
            if stack:
                stack[-1][4] += w
                stack[-1][5] += c

    event.register("numba:compile", Listener())
    c_start, w_start = time.process_time(), time.perf_counter()
    sys.argv = ["om_flexarm"] + argv
    try:
        runpy.run_module("om_flexarm", run_name="__main__")
    except SystemExit:
        pass
    cpu, wall = time.process_time() - c_start, time.perf_counter() - w_start
    rows.sort(key=lambda r: -r["own_cpu_s"])
    print(f"\n{'own cpu':>8s} {'incl cpu':>8s} {'own wall':>8s}  function (signature)", file=sys.stderr)
    for r in rows:
        if r["own_cpu_s"] < 0.05:
            continue
        print(f"{r['own_cpu_s']:8.2f} {r['cpu_s']:8.2f} {r['own_wall_s']:8.2f}  {'  ' * r['depth']}{r['name']}"
              f" ({r['signature'][:150]})", file=sys.stderr)
    outer = [r for r in rows if r["depth"] == 0]
    ours = [r for r in rows if r["name"].startswith("om_flexarm.")]
    own = sum(r["own_cpu_s"] for r in ours)
    print(f"om_flexarm functions: {len(ours)} compilations, {own:.1f} s own CPU; numba's own helpers (typed "
          f"beneath them): {sum(r['own_cpu_s'] for r in rows) - own:.1f} s", file=sys.stderr)
    by_name = {}
    for r in ours:
        by_name.setdefault(r["name"], []).append(r["signature"])
    for name, sigs in by_name.items():
        if len(sigs) > 1:
            print(f"compiled {len(sigs)} times: {name}", file=sys.stderr)
    print(f"compilations: {len(rows)}, outermost {len(outer)}: {sum(r['cpu_s'] for r in outer):.1f} s CPU, "
          f"{sum(r['wall_s'] for r in outer):.1f} s wall; process {cpu:.1f} s CPU, {wall:.1f} s wall",
          file=sys.stderr)
    if out_json:
        with open(out_json, "w") as fh:
            json.dump({"argv": argv, "process_cpu_s": cpu, "process_wall_s": wall, "rows": rows}, fh, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
