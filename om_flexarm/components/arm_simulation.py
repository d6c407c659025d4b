"""ArmSimulation: outer diameters -> joint-angle, nodal-displacement and joint-torque histories of the task.

The paper's dynamic simulation (section 2, eqs. 2-9, then the modal transformation of eta): a thin wrapper
of the case kind's simulation (:meth:`om_flexarm.case.kind.ModelKind.simulate`: the planar
:func:`om_flexarm.model.simulate_arm`, or the spatial core, whose nodal displacements are ``[u, v, w, rx, ry, rz]``
per node).  Stresses and the deviation are recovered downstream, by
:class:`~om_flexarm.components.ResponseRecovery`, with analytic partials.  Its partials are finite differences
(the paper's "overall finite differences" restricted to the one expensive discipline); ``fd_step``,
``fd_form`` and ``fd_step_calc`` are options, and ``derivatives`` is the design problem's option
(``fd-partials``, ``fd-totals``: these finite differences).  With ``derivatives='exact'`` they are instead the exact
derivatives of the computed histories (:func:`om_flexarm.model.sensitivity.simulate_with_sensitivities`:
Nelson's method for the modes and the tangent of the fixed-step time integration), computed only when
OpenMDAO asks for partials (at SLSQP's iterates, not at its line-search trials).

Why the input is the diameters and not (A, I, c): the core builds the sections itself, and differencing the
simulation with respect to the n_d diameters costs n_d simulations per gradient, against 3 n_elements for
the section properties (12 instead of 4 for the paper's case, 48 with 8 elements per link).
:class:`~om_flexarm.components.SectionGeometry` computes the same A, I, c, with analytic partials, for the
weight and for the record.

A failure of the model at a design (:data:`MODEL_FAILURES`: a diverging integration, an eigenproblem
that is not positive definite, an overflow, memory) must not raise inside the driver:
``ScipyOptimizeDriver`` cannot recover from an exception and the whole run would be lost.  With
``on_failure='penalty'`` (default) the component warns, counts the failure (``n_failures``) and sets
``failed = 1``; :class:`~om_flexarm.components.ResponseRecovery` then returns histories that violate every
constraint by its ``penalty_factor``, so that SLSQP's line search backs off.  ``on_failure='raise'``
re-raises as ``om.AnalysisError``.
"""
from __future__ import annotations

import warnings
from collections import OrderedDict

import numpy as np
import openmdao.api as om

from ..case import Case
from ..model.budget import ModelLimitError
from ..model.integration import SimulationError
from . import options as _options
from .options import declare as declare_options
from .options import new_value

FD_FORMS, FD_STEP_CALCS = _options.FD_FORMS, _options.FD_STEP_CALCS     # re-exported (their home: options.py)

# what the model raises at a design it cannot simulate (programming errors are not caught): the
# integration fails, an eigenproblem is not positive definite, an overflow, memory, the work or memory
# budget (model.budget.BudgetError) or the small-deformation range (model.recovery.ValidityError; checked
# on the final design by run_problem, not on SLSQP's trial designs, whose large deviations already violate
# the deviation constraint and so steer the optimiser back: their values are kept, as in 0.1)
MODEL_FAILURES = (SimulationError, ModelLimitError, ArithmeticError, np.linalg.LinAlgError, MemoryError)


def exact_derivatives_refusal(case: Case, method: str = "dynamic") -> str:
    """Why exact derivatives (``derivatives='exact'``) cannot be had for ``case`` and ``method``, in one line
    naming the setting and what it needs; '' when they can (docs/sensitivities.md)."""
    if method != "dynamic":
        return f"derivatives 'exact' need method 'dynamic' (they are those of the simulation), got {method!r}"
    if case.design.duration_free:
        return (f"{case.source}: design.objective: derivatives 'exact' are those with respect to the diameters; "
                f"with the motion time a design variable ({case.design.objective!r}) expected 'fd-partials' or "
                f"'fd-totals'")
    return case.kind.exact_derivatives_refusal(case)


class ArmSimulation(om.ExplicitComponent):
    """Coupled rigid-elastic simulation of the arm along the case's task (FD partials, or exact ones)."""

    def __init__(self, **kwargs):
        if "derivatives" in kwargs:     # 'fd', its old value of 'fd-partials' (still works, with a DeprecationWarning)
            kwargs["derivatives"] = new_value("derivatives", kwargs["derivatives"])
        super().__init__(**kwargs)

    def initialize(self):
        self.options.declare("case", types=Case, desc="the validated case (arm, task, simulation options)")
        # fd_step, fd_form, fd_step_calc, method, on_failure, derivatives: the design problem's options, declared
        # once (om_flexarm.components.options); the group hands them down (SIMULATION_OPTIONS).  derivatives:
        # 'exact', exact partials of the computed histories; 'fd-partials' or 'fd-totals', finite-difference
        # partials (with 'fd-totals' the group differences its totals and OpenMDAO does not ask for them)
        declare_options(self.options, ("fd_step", "fd_form", "fd_step_calc", "method", "on_failure", "derivatives"))
        self.options.declare("cache_size", types=int, default=4,
                             desc="responses kept by design, so that repeated designs are not re-simulated")

    def setup(self):
        case = self.options["case"]
        self.n_simulations = 0
        self.n_failures = 0
        self.last_response = None
        self._cache = OrderedDict()
        probe = case.arm()
        n_t = case.n_output_points          # the motion's N_t samples and the settle window's
        n_l, n_u = probe.n_links, case.n_nodal_dofs

        self.add_input("D", val=case.initial_diameters_m, units="m",
                       desc="outer diameter of each design segment (D11, D12, D21, ...)")
        self._drive_T = None
        if case.drives is not None:      # [drives]: each drive's mass at the previous link's tip follows its size
            self._drive_T = np.asarray(case.drives.rated_torque_Nm, dtype=float)
            self.add_input("drive_rated_torque", val=self._drive_T, units="N*m",
                           desc="rated torque of each joint's drive (its mass sits at the previous link's tip)")
        # co-design (docs/co-design.md): the controller's gains and the motion time as inputs
        self._codesign = {}
        if case.design.gains_free:
            ctrl = case.simulation.control
            self._codesign["kp"] = np.asarray(ctrl.kp_Nm_rad, dtype=float)
            self._codesign["kd"] = np.asarray(ctrl.kd_Nms_rad, dtype=float)
            self.add_input("kp", val=self._codesign["kp"], units="N*m/rad",
                           desc="proportional gain of each joint's controller, from the base")
            self.add_input("kd", val=self._codesign["kd"], units="N*m*s/rad",
                           desc="derivative gain of each joint's controller, from the base")
            if case.integral_joints:
                self._codesign["ki"] = np.asarray(ctrl.ki_Nm_rad_s, dtype=float)
                self.add_input("ki", val=self._codesign["ki"], units="N*m/(rad*s)",
                               desc="integral gain of each joint's controller, from the base")
        if case.design.duration_free:
            self._codesign["T"] = np.array([case.duration_s])
            self.add_input("T", val=case.duration_s, units="s", desc="motion time T of the task (the reference "
                           "scaled in time, Case.with_duration)")
        self.add_output("t", val=case.time_grid_s, units="s", desc="output time grid")
        self.add_output("theta", shape=(n_t, n_l), units="rad", desc="relative joint angle histories")
        self.add_output("nodal_displacements", shape=(n_t, n_u), units=None,
                        desc="nodal displacements of every link in its own frame, root nodes included: "
                             "[u (m), v (m), psi (rad)] per node, links from the base")
        self.add_output("torque", shape=(n_t, n_l), units="N*m", desc="joint torque histories")
        self.add_output("failed", val=0.0, units=None, desc="1 if the simulation failed (penalty values downstream)")
        act = case.actuators
        limits = [max(p, r) for p, r in zip(act.peak_torque_Nm or [0.0] * n_l, act.rms_torque_Nm or [0.0] * n_l)]
        self._penalty_torque = 10.0 * np.asarray(limits)            # 0 where a joint has no limit
        opts = self.options
        self._sensitivities = (None, None)
        if opts["derivatives"] == "exact":
            why = exact_derivatives_refusal(case, opts["method"])
            if why:
                raise ValueError(f"{self.msginfo}: {why}")
            self.declare_partials(["theta", "nodal_displacements", "torque"], "D")
            if case.drives is not None and case.drives.sized_joints:     # the drive masses: finite differences
                self.declare_partials(["theta", "nodal_displacements", "torque"], "drive_rated_torque",
                                      method="fd", step=opts["fd_step"], form=opts["fd_form"],
                                      step_calc=opts["fd_step_calc"])
        else:
            self.declare_partials(["theta", "nodal_displacements", "torque"], "D",
                                  method="fd", step=opts["fd_step"], form=opts["fd_form"],
                                  step_calc=opts["fd_step_calc"])
            if case.drives is not None and case.drives.sized_joints:
                self.declare_partials(["theta", "nodal_displacements", "torque"], "drive_rated_torque",
                                      method="fd", step=opts["fd_step"], form=opts["fd_form"],
                                      step_calc=opts["fd_step_calc"])
        for name in self._codesign:       # the gains and T: finite differences (relative steps: rel_element)
            self.declare_partials(["theta", "nodal_displacements", "torque"], name, method="fd",
                                  step=opts["fd_step"], form=opts["fd_form"], step_calc=opts["fd_step_calc"])

    def _sized_case(self):
        """The case with its drives at the current sizes (the case itself without [drives]), and with the current
        gains and motion time where they are design variables."""
        case = self.options["case"]
        case = case if self._drive_T is None else case.with_drive_sizes(self._drive_T)
        c = self._codesign
        if "kp" in c:
            case = case.with_gains(c["kp"], c["kd"], c.get("ki"))
        if "T" in c:
            case = case.with_duration(float(c["T"][0]))
        return case

    def _set_drives(self, inputs):
        if self._drive_T is not None:
            self._drive_T = np.array(inputs["drive_rated_torque"], dtype=float)
        for name in self._codesign:
            self._codesign[name] = np.array(inputs[name], dtype=float)

    def _key(self, diameters_m) -> bytes:
        """The cache key of a design: the diameters, the drives' sizes, the gains and T."""
        return (np.asarray(diameters_m, dtype=float).tobytes()
                + (b"" if self._drive_T is None else self._drive_T.tobytes())
                + b"".join(v.tobytes() for v in self._codesign.values()))

    def _response(self, diameters_m):
        return self._simulated(diameters_m)[0]

    def _simulated(self, diameters_m):
        """(response or None, the dynamics it was simulated with or None), cached by design: with exact
        derivatives the dynamics (modes, invariants; the case kind's :meth:`~om_flexarm.case.kind.ModelKind.dynamics`)
        are kept for :meth:`sensitivities`."""
        key = self._key(diameters_m)
        if key in self._cache:
            self._cache.move_to_end(key)
            return self._cache[key]
        self.n_simulations += 1
        dyn = None
        try:
            case = self._sized_case()
            kind, d = case.kind, np.array(diameters_m, dtype=float)      # the case's model kind (case.kind)
            if self.options["method"] == "dynamic":
                if self.options["derivatives"] == "exact":      # built (and budget-checked) once for both
                    dyn = kind.dynamics(case, d)
                response = kind.simulate(case, d, dynamics=dyn)
            else:
                response = kind.postures(case, d, self.options["method"])
        except MODEL_FAILURES as exc:
            self.n_failures += 1
            if self.options["on_failure"] == "raise":
                design_mm = np.round(np.asarray(diameters_m) * 1e3, 6).tolist()
                raise om.AnalysisError(f"{self.msginfo}: simulation failed at D = {design_mm} mm: {exc}") from exc
            warnings.warn(f"{self.pathname}: simulation failed at D = {np.asarray(diameters_m) * 1e3} mm "
                          f"({exc}); returning penalty values", RuntimeWarning, stacklevel=2)
            response, dyn = None, None
        self._cache[key] = (response, dyn)
        while len(self._cache) > self.options["cache_size"]:
            self._cache.popitem(last=False)
        return response, dyn

    def compute(self, inputs, outputs):
        self._set_drives(inputs)
        response = self._response(inputs["D"])
        if response is None:
            outputs["theta"] = 0.0
            outputs["nodal_displacements"] = 0.0
            outputs["torque"] = self._penalty_torque     # violates every torque limit, as the recovery does
            outputs["failed"] = 1.0
        else:
            outputs["theta"] = response.theta_rad
            outputs["nodal_displacements"] = np.concatenate(
                [d.reshape(len(response.t_s), -1) for d in response.nodal_displacements], axis=1)
            outputs["torque"] = response.torques_Nm
            outputs["failed"] = 0.0
            if "T" in self._codesign:
                outputs["t"] = response.t_s
            if not self.under_approx:
                self.last_response = response

    def compute_partials(self, inputs, partials):
        """Exact partials (``derivatives='exact'``) of the histories at the current diameters."""
        if self.options["derivatives"] != "exact":
            return
        self._set_drives(inputs)
        sens = self.sensitivities(inputs["D"])
        for name, value in (("theta", None if sens is None else sens.theta_rad),
                            ("nodal_displacements", None if sens is None else sens.nodal_displacements),
                            ("torque", None if sens is None else sens.torques_Nm)):
            partials[name, "D"] = 0.0 if value is None else value.reshape(-1, value.shape[-1])

    def sensitivities(self, diameters_m):
        """The exact :class:`~om_flexarm.model.sensitivity.Sensitivities` at ``diameters_m`` (m), or None if
        the simulation failed there (its penalty values do not depend on the design)."""
        key = self._key(diameters_m)
        if self._sensitivities[0] == key:
            return self._sensitivities[1]
        response, dyn = self._simulated(diameters_m)
        sens = None
        if response is not None:
            case = self._sized_case()
            d = np.array(diameters_m, dtype=float)
            try:
                sens = case.kind.sensitivities(case, d, response, dynamics=dyn)
            except MODEL_FAILURES as exc:
                warnings.warn(f"{self.pathname}: sensitivities failed at D = {d * 1e3} mm ({exc}); partials set "
                              "to zero", RuntimeWarning, stacklevel=2)
        self._sensitivities = (key, sens)
        return sens
