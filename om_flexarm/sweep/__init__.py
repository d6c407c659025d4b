"""Design studies at scale: sweeps of case keys, multistart and Pareto fronts, run as Dask tasks.

``om-flexarm sweep SWEEP.toml`` (:mod:`om_flexarm.sweep.cli`); the sweep file format is in
:mod:`om_flexarm.sweep.spec`, the points in :mod:`om_flexarm.sweep.plan`, the execution, resume and
results table in :mod:`om_flexarm.sweep.runner`.  Dask (``pip install 'om_flexarm[sweep]'``) is needed
only to run a sweep, not to read or plan one.
"""
from .plan import Point, plan
from .runner import run_sweep
from .spec import SweepError, SweepSpec, load_sweep

__all__ = ["Point", "SweepError", "SweepSpec", "load_sweep", "plan", "run_sweep"]
