"""build_problem: the paper's design problem (eq. 1) as a ready-to-run OpenMDAO problem.

    minimise   W(D)                         (structural weight, ``geometry.weight``)
    subject to g_bar_j(D) >= 0              (one equivalent constraint per constraint history)
               lower <= D <= upper          (the case's bounds, in mm at the problem boundary)

solved by ``ScipyOptimizeDriver`` with SLSQP (the paper used NLPQL, also SQP), by default with a move limit
on the diameters and restarts that confirm its success (:mod:`om_flexarm.problem.move_limit`).  The model is one
:class:`~om_flexarm.components.ArmDesignGroup`, which declares the design variables, objective and
constraints itself; this module adds the driver, the recorders and the progress lines.

Derivatives (``derivatives=``):

* ``'fd-partials'``: only the simulation is differenced (its FD partials); geometry, recovery, constraint
  histories and the aggregation have analytic partials and OpenMDAO chains them;
* ``'fd-totals'``: the paper's "overall finite differences" (the group's ``approx_totals``);
* ``'exact'``: no finite differences anywhere: the simulation's partials are the exact derivatives of the
  computed histories (:mod:`om_flexarm.model.sensitivity`; planar and spatial cases, docs/sensitivities.md).

With MCC the two differ where the critical time jumps between grid points: FD totals blend the left and
right derivatives (the paper's argument), FD partials take the derivative at the current critical point.

Recording: an ``om.SqliteRecorder`` on the driver records design variables, objective, constraints and
``recovery.max_deviation``, ``recovery.max_abs_stress`` for every driver model evaluation (one case per
evaluation, named in order across the restarts of ``ks-adaptive``) and the total derivatives at every
SLSQP iterate (the evaluations with derivatives are the iterates, the others line-search trials), and
:func:`om_flexarm.run_problem` records the final design's full histories as the problem case ``'final'``
(its ``success`` field says whether the run converged).
"""
from __future__ import annotations

import dataclasses
from pathlib import Path

import openmdao.api as om

from ..case import Case
from ..components import options as opts
from ..components.aggregations import aggregation as aggregation_entry, aggregation_settings
from ..components.arm_design_group import ArmDesignGroup
from ..components.arm_simulation import exact_derivatives_refusal
from ..model.budget import BudgetError
from .move_limit import MoveLimitedSLSQP
from .progress import ProgressReporter
from .recording import create_recording

# glob patterns: the single-task paths and those of every task of a multi-task design (tasks.<name>.)
DRIVER_INCLUDES = ["*recovery.max_deviation", "*recovery.max_abs_stress", "*simulation.failed"]


def posture_case(case: Case, n_postures: int) -> Case:
    """``case`` sampled at ``n_postures`` instants over its task (no settling time): the postures' grid."""
    sim = dataclasses.replace(case.simulation, n_time_points=n_postures, settle_time_s=0.0)
    return dataclasses.replace(case, simulation=sim)


class DenseGridError(BudgetError):
    """The dense grid of critical points (``aggregation_options['dense_spacing_s']``) is over the budget."""

    def __init__(self, spacing_s: float, samples: float):
        self.spacing_s, self.samples = spacing_s, samples
        self.detail = (f"the dense grid of critical points would hold {samples:.3g} samples over the task, over "
                       f"the simulation budget; expected a larger spacing (default 1e-3 s)")
        super().__init__(f"aggregation_options['dense_spacing_s'] = {spacing_s:g} s: {self.detail}")


_D = opts.defaults()      # every keyword's default below is the option's declared one (components/options.py)
DEFAULT_POSTURES = opts.DEFAULT_POSTURES     # re-exported (its home: components/options.py)


def build_problem(case: Case, aggregation: str = _D["aggregation"], rho: float | None = _D["rho"],
                  derivatives: str = _D["derivatives"], recorder: str | Path | None = None, *,
                  fd_step: float = _D["fd_step"], fd_form: str = _D["fd_form"],
                  fd_step_calc: str = _D["fd_step_calc"], tol: float = _D["tol"], maxiter: int = _D["maxiter"],
                  first_step_mm: float = _D["first_step_mm"], on_failure: str = _D["on_failure"],
                  progress: bool = False, aggregation_options: dict | None = None, name: str | None = None,
                  overwrite: bool = False, method: str = _D["method"], n_postures: int | None = _D["n_postures"],
                  move_limit: float | str | None = _D["move_limit"],
                  confirm_restarts: int | None = _D["confirm_restarts"],
                  dense_spacing_s: float | None = _D["dense_spacing_s"], ks_rho: float | None = None) -> om.Problem:
    """The set-up design problem of ``case``; run it with :func:`om_flexarm.run_problem`.

    The design problem's options (``aggregation`` ... ``dense_spacing_s``) are declared once, in
    :data:`om_flexarm.components.options.OPTIONS` (type, default, choices or bounds, unit, help); ``om-flexarm
    optimize`` takes each as the flag of the same name (``--fd-step``) and a sweep file's ``[optimization]``
    table as the key of the same name; each keyword's default is the declared one (None: given another way or
    following from the others, below).  ``ks_rho``: the old name of ``rho`` (still works, with a
    DeprecationWarning; pass ``rho``).

    ``aggregation``: a name of :data:`om_flexarm.components.AGGREGATIONS` (``om-flexarm optimize
    --help`` lists them; default ``'ks-adaptive'``).  ``rho``: the KS factor c (rho) of ks, ks-lower and
    ie, the first rho of ks-adaptive (default: ``aggregation_options['rho']``, else 50); it is one setting
    with two ways in: ``rho=30`` and ``aggregation_options={"rho": 30}`` give the same run, and both
    with two values are refused; so is ``dense_spacing_s`` and ``aggregation_options['dense_spacing_s']``.
    ``recorder``: a .sql file path to record to (default None: no
    recording); relative paths are taken from the current directory, not from OpenMDAO's
    ``{problem_name}_out`` folder; an existing file is refused
    (:class:`om_flexarm.problem.recording.RecorderExistsError`) unless ``overwrite=True``.
    ``progress``: print one line per SLSQP iteration (:mod:`om_flexarm.problem.progress`).
    ``method``: ``'dynamic'`` (the paper's coupled simulation, default), or the conventional design basis
    ``'static-postures'`` / ``'quasi-static-postures'`` at ``n_postures`` instants over the task (default
    :data:`DEFAULT_POSTURES`; given with ``'dynamic'`` it is refused, as it would be ignored)
    (:mod:`om_flexarm.model.postures`; the design is then checked dynamically by
    :func:`om_flexarm.run_problem`'s fine-grid check, which always simulates).
    ``aggregation_options``: the aggregation's settings (:func:`om_flexarm.components.aggregation_settings`),
    e.g. ``{"dense_spacing_s": 5e-4}``: critical points run the simulation on a grid of spacing at most this
    (default 1 ms; :meth:`~om_flexarm.components.Aggregation.chain_case`).
    ``move_limit``: SLSQP's every step moves each diameter by at most this fraction of its current value
    (default 0.2), and ``confirm_restarts`` (default 3) restarts of SLSQP from its end confirm its success
    (:mod:`om_flexarm.problem.move_limit`, docs/convergence.md); ``move_limit=None`` (or ``'off'``) is plain
    SLSQP, the optimiser before the move limit (one run, no limit, no restarts: ``confirm_restarts`` above 0
    is refused with it, as it would be ignored).
    Every argument is checked before anything is built; a bad one raises a one-line ValueError naming it.
    A case whose simulation at the initial design exceeds the work or memory budget is refused
    (:class:`om_flexarm.BudgetError`, :mod:`om_flexarm.model.budget`).
    """
    if not isinstance(case, Case):
        raise TypeError(f"case: expected an om_flexarm Case (om_flexarm.load_case), got {type(case).__name__}")
    rho_label = "rho"
    if ks_rho is not None:             # the old name: a DeprecationWarning naming rho
        opts.warn_old_name("ks_rho")
        if rho is not None and rho != ks_rho:
            raise ValueError(f"ks_rho = {ks_rho!r} and rho = {rho!r}: the KS factor given twice with two values "
                             f"(ks_rho is the old name of rho); pass rho")
        rho, rho_label = ks_rho, "ks_rho"
    given = dict(aggregation=aggregation, rho=rho, dense_spacing_s=dense_spacing_s, derivatives=derivatives,
                 method=method, n_postures=n_postures, tol=tol, maxiter=maxiter, move_limit=move_limit,
                 confirm_restarts=confirm_restarts, first_step_mm=first_step_mm, on_failure=on_failure,
                 fd_step=fd_step, fd_form=fd_form, fd_step_calc=fd_step_calc)
    values = {}
    for key, value in given.items():
        label = rho_label if key == "rho" else key
        values[key] = opts.check(key, value, label)
    opts.check_together(values)
    values = opts.resolve(values)
    # rho and dense_spacing_s are also aggregation settings: one setting, two ways in, two values refused
    options = dict(aggregation_options or {})
    for key in opts.AGGREGATION_SETTINGS:
        if values[key] is None:
            continue
        given_too = options.get(key)
        if given_too is not None and (isinstance(given_too, bool) or not isinstance(given_too, (int, float))
                                      or float(given_too) != values[key]):
            label = rho_label if key == "rho" else key
            raise ValueError(f"{label} = {opts.shown(values[key])} and aggregation_options[{key!r}] = "
                             f"{opts.shown(given_too)}: the setting given twice with two values; pass one of them")
        options[key] = values[key]
    settings = aggregation_settings(options)
    aggregation, method = values["aggregation"], values["method"]
    if values["derivatives"] == "exact" and exact_derivatives_refusal(case, method):
        raise ValueError(exact_derivatives_refusal(case, method))
    # the work and memory of one simulation of every task at the initial design, before anything is built (on
    # the grid the chain runs on: the dense grid of critical points, Aggregation.chain_case)
    for k in range(len(case.task_list)):
        task = case.for_task(k)
        chain = aggregation_entry(aggregation).chain_case(task, settings) if method == "dynamic" else task
        try:
            chain.check_budget()
        except BudgetError:
            if chain is task:
                raise
            raise DenseGridError(settings["dense_spacing_s"], float(chain.n_output_points)) from None
    if method != "dynamic":
        case = posture_case(case, values["n_postures"])
    model = ArmDesignGroup(case=case, rho=float(settings["rho"]),
                           aggregation_options={k: v for k, v in settings.items() if k != "rho"},
                           **{k: values[k] for k in opts.GROUP_OPTIONS if k != "rho"})
    prob = om.Problem(model, name=name, reports=False)
    move_limit = values["move_limit"]
    optimizer = "SLSQP" if move_limit is None else MoveLimitedSLSQP(move_limit, values["confirm_restarts"])
    prob.driver = om.ScipyOptimizeDriver(optimizer=optimizer, tol=values["tol"], maxiter=values["maxiter"],
                                         disp=False)
    # constraint values with a zero gradient are expected (unused critical-point slots, unstressed points);
    # OpenMDAO's DerivativesWarning would list their indices; the progress lines note them once instead
    prob.driver.options["singular_jac_behavior"] = "ignore"
    if recorder is not None:
        rec = om.SqliteRecorder(str(create_recording(recorder, overwrite)))
        prob.driver.add_recorder(rec)
        prob.driver.recording_options["includes"] = list(DRIVER_INCLUDES)
        prob.add_recorder(rec)
        prob.recording_options["includes"] = ["*"]
        # the total derivatives of every SLSQP iterate: they mark which evaluations are iterates and which
        # line-search trials (om_flexarm.figures.recordings), and cost a few numbers per iteration
        prob.driver.recording_options["record_derivatives"] = True
    if progress:
        prob.driver.add_recorder(ProgressReporter())
        prob.driver.recording_options["includes"] = list(DRIVER_INCLUDES)
        prob.driver.recording_options["record_derivatives"] = True     # one progress line per iteration
    prob.setup()
    prob.set_val("design.D", case.initial_diameters_m * 1e3, units="mm")
    return prob
