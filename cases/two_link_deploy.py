"""The paper's example as an ordinary OpenMDAO run script.

    python cases/two_link_deploy.py                          # adaptive KS (the MCC optimum, robustly)
    python cases/two_link_deploy.py --aggregation critical-points
    python cases/two_link_deploy.py --aggregation mcc        # the paper's most critical constraint
    python cases/two_link_deploy.py --aggregation ks --rho 30
    openmdao n2 cases/two_link_deploy.py                     # the model's N2 diagram

Its flags ``--aggregation``, ``--rho``, ``--derivatives`` and ``--maxiter`` are the design problem's options as
``om-flexarm optimize`` takes them, made from their one declaration (om_flexarm/components/options.py: the same
defaults, choices, help and one-line error).

Records to two_link_deploy_<label>.sql in the current directory (``--record`` to change); an existing
recording is refused unless ``--overwrite``.  An ``openmdao`` command that only looks at the model (``n2``,
``tree``, ...) stops at its first ``final_setup``, before anything is recorded or printed: it leaves no
recording behind and prints no progress lines.
"""
import argparse
from pathlib import Path

import om_flexarm
from om_flexarm.components.aggregations import aggregation_help
from om_flexarm.components.options import OPTIONS, add_arguments

HERE = Path(__file__).resolve().parent
# the design problem's options this script takes: their flags, defaults, choices, help and checks are the
# declarations of om_flexarm/components/options.py, as om-flexarm optimize's
SCRIPT_OPTIONS = ("aggregation", "rho", "derivatives", "maxiter")


def make_problem(aggregation=OPTIONS["aggregation"].default, rho=OPTIONS["rho"].default,
                 derivatives=OPTIONS["derivatives"].default, recorder=None, overrides=(), overwrite=False,
                 progress=True, maxiter=OPTIONS["maxiter"].default):
    case = om_flexarm.load_case(HERE / "two_link_deploy.toml", overrides)
    return om_flexarm.build_problem(case, aggregation, rho=rho, derivatives=derivatives, recorder=recorder,
                                    progress=progress, overwrite=overwrite, maxiter=maxiter)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
                                     epilog="aggregations (--aggregation):\n" + aggregation_help())
    add_arguments(parser, SCRIPT_OPTIONS)
    parser.add_argument("--record", default=None, help="recording file (.sql)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing recording file")
    args = parser.parse_args(argv)
    if args.rho is None:                # not given: the declared default (50)
        args.rho = OPTIONS["rho"].default
    label = "ks" + f"{args.rho:g}" if args.aggregation == "ks" else args.aggregation
    # the model alone, set up once without a recording or progress lines: `openmdao n2` (and the other commands
    # that only inspect the model) stop at this first final_setup and exit, leaving nothing behind
    model_only = make_problem(args.aggregation, args.rho, args.derivatives, None, args.overrides, progress=False)
    model_only.final_setup()
    model_only.cleanup()
    prob = make_problem(args.aggregation, args.rho, args.derivatives,
                        args.record or f"two_link_deploy_{label}.sql", args.overrides, args.overwrite,
                        maxiter=args.maxiter)
    result = om_flexarm.run_problem(prob)
    print(f"{label}: success {result.success}, weight {result.weight_N:.4f} N, diameters "
          + ", ".join(f"{d:.3f}" for d in result.diameters_mm) + f" mm, {result.iterations} iterations, "
          f"max deviation {result.max_deviation_m * 1e3:.4f} mm, max |stress| {result.max_abs_stress_Pa / 1e6:.2f} MPa")
    return result


if __name__ == "__main__":
    main()
