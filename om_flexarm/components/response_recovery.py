"""ResponseRecovery: joint-angle and nodal-displacement histories -> fibre stresses and end-effector deviation.

The paper's recovery step (section 2, after the integration): "the element stresses are computed by the
stress-displacement relations.  The displacements of the points of interest in the global reference
frame are found by using theta and the nodal displacements in the body frames.  The deviation of a point
is defined as the difference between the global displacements of that point in the flexible and rigid
models."  A thin wrapper of :class:`om_flexarm.model.recovery.StressRecovery` and
:class:`~om_flexarm.model.recovery.EndEffectorKinematics`; the rigid path is the rigid forward
kinematics of the case's prescribed joint motion, computed once.

Partials are analytic and sparse (checked by complex step, ``set_check_partial_options``): the stresses are
linear in the nodal displacements and in the outer-fibre distances ``c`` (from
:class:`~om_flexarm.components.SectionGeometry`); the deviation needs the end-effector Jacobians.  When the
simulation failed (``failed = 1``) every output holds ``penalty_factor`` times its allowable and the
partials are zero, so that SLSQP's line search backs off.
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..case import Case
from ..model.recovery import deviation, end_effector_kinematics_of, stress_recovery_of
from ..model.trajectory import forward_kinematics


def declare_deviation_partials(comp: om.ExplicitComponent, n_t: int, n_l: int, n_u: int, tip, mode: str):
    """Declare the sparse partials of ``deviation`` (and dense ones of ``max_deviation``) with respect to
    ``theta`` (n_t, n_l) and ``nodal_displacements`` (n_t, n_u): each deviation sample depends on the joint
    angles and the tip columns ``tip`` of its own time, and with ``mode='displacement'`` of t = 0 too."""
    r_th, c_th, r_u, c_u = [], [], [], []
    for k in range(n_t):
        for s in ([k] if (mode == "position" or k == 0) else [k, 0]):
            r_th += [k] * n_l
            c_th += list(s * n_l + np.arange(n_l))
            r_u += [k] * len(tip)
            c_u += list(s * n_u + np.asarray(tip))
    comp.declare_partials("deviation", "theta", rows=r_th, cols=c_th)
    comp.declare_partials("deviation", "nodal_displacements", rows=r_u, cols=c_u)
    comp.declare_partials("max_deviation", ["theta", "nodal_displacements"])


def add_end_effector_outputs(comp: om.ExplicitComponent, n_t: int, n_dim: int, n_l: int, n_u: int, tip, mode: str):
    """Add the outputs ``end_effector`` (n_t, n_dim), ``deviation`` (n_t) and ``max_deviation`` of a planar
    (n_dim = 2) or spatial (3) recovery and declare their sparse partials: the end effector at a time depends on
    the joint angles ``theta`` (n_t, n_l) and the tip columns ``tip`` of the ``nodal_displacements`` (n_t, n_u)
    of that time (:func:`declare_deviation_partials` for the deviation)."""
    comp.add_output("end_effector", shape=(n_t, n_dim), units="m", desc="global end-effector position")
    comp.add_output("deviation", shape=n_t, units="m", desc="norm of the end effector's deviation from the rigid path")
    comp.add_output("max_deviation", val=0.0, units="m", desc="maximum of the deviation over the grid")
    ee_rows = np.arange(n_t * n_dim)
    comp.declare_partials("end_effector", "theta", rows=np.repeat(ee_rows, n_l),
                          cols=(np.repeat(np.arange(n_t), n_dim * n_l) * n_l + np.tile(np.arange(n_l), n_dim * n_t)))
    comp.declare_partials("end_effector", "nodal_displacements", rows=np.repeat(ee_rows, tip.size),
                          cols=(np.repeat(np.arange(n_t), n_dim * tip.size) * n_u + np.tile(tip, n_dim * n_t)))
    declare_deviation_partials(comp, n_t, n_l, n_u, tip, mode)


def set_deviation_partials(partials, diff, d_theta, d_tip, tip, mode: str, n_l: int, n_u: int):
    """The partials of ``deviation`` and ``max_deviation`` (declared by :func:`declare_deviation_partials`) from
    the end effector's offset from the rigid path ``diff`` (n_t, n_dim; both since t = 0 with
    ``mode='displacement'``) and its Jacobians ``d_theta`` (n_t, n_dim, n_l) and ``d_tip`` (n_t, n_dim, len(tip))
    with respect to the joint angles and the tip columns ``tip`` of the nodal displacements."""
    n_t = len(diff)
    dev = np.sqrt(np.sum(diff**2, axis=1))
    e = np.divide(diff, dev[:, None], out=np.zeros_like(diff), where=np.abs(dev[:, None]) > 1e-300)
    g_th = np.einsum("ti,tik->tk", e, d_theta)                  # d dev_t / d theta_t
    g_u = np.einsum("ti,tik->tk", e, d_tip)
    vals_th, vals_u = [], []
    for k in range(n_t):
        vals_th.append(g_th[k])
        vals_u.append(g_u[k])
        if mode == "displacement" and k > 0:
            vals_th.append(-np.einsum("i,ik->k", e[k], d_theta[0]))
            vals_u.append(-np.einsum("i,ik->k", e[k], d_tip[0]))
    partials["deviation", "theta"] = np.concatenate(vals_th)
    partials["deviation", "nodal_displacements"] = np.concatenate(vals_u)

    k = _argmax_real(dev)
    row_th, row_u = np.zeros((n_t, n_l), dtype=g_th.dtype), np.zeros((n_t, n_u), dtype=g_u.dtype)
    row_th[k] = g_th[k]
    row_u[k, tip] = g_u[k]
    if mode == "displacement" and k > 0:
        row_th[0] -= np.einsum("i,ik->k", e[k], d_theta[0])
        row_u[0, tip] -= np.einsum("i,ik->k", e[k], d_tip[0])
    partials["max_deviation", "theta"] = row_th.ravel()[None, :]
    partials["max_deviation", "nodal_displacements"] = row_u.ravel()[None, :]


def _argmax_real(a):
    return int(np.argmax(np.real(a)))


class RecoveryBase(om.ExplicitComponent):
    """The options of the planar and the spatial recovery and what both give when the simulation failed
    (``failed = 1``): the stresses and the deviation at ``penalty_factor`` times their allowables, the end effector
    on the rigid path (``_r_rigid``, set by the subclass) and every partial zero."""

    def initialize(self):
        self.options.declare("case", types=Case, desc="the validated case (links, task, constraints)")
        self.options.declare("penalty_factor", types=float, default=10.0,
                             desc="outputs of a failed simulation, in allowables")

    def _failed(self, inputs) -> bool:
        return bool(np.real(inputs["failed"]) > 0.5)

    def _failed_outputs(self, outputs):
        c = self.options["case"].constraints
        k = self.options["penalty_factor"]
        outputs["stress"] = k * c.allowable_stress_Pa
        outputs["deviation"] = k * c.max_deviation_m
        outputs["end_effector"] = self._r_rigid

    @staticmethod
    def _failed_partials(partials):
        for key in partials:
            partials[key] = 0.0


class ResponseRecovery(RecoveryBase):
    """Fibre stresses at the top and bottom of every node and the end effector's deviation from the rigid path."""

    def setup(self):
        case = self.options["case"]
        n_t = case.n_output_points
        n_l, n_u = len(case.links), case.n_nodal_dofs
        n_e = sum(link.n_elements for link in case.links)
        self._stress_map = stress_recovery_of(case.links)
        self._ee_kinematics = end_effector_kinematics_of(case.links)
        self._deviation_mode = case.simulation.deviation
        t = case.time_grid_s
        theta_ref = case.make_trajectory().joint_motion(t)[0]
        self._r_rigid = forward_kinematics([link.length_m for link in case.links], theta_ref)[:, -1]
        self.stress_labels = case.stress_labels
        n_s = len(self.stress_labels)
        self._sizes = (n_t, n_l, n_u, n_s)

        self.add_input("theta", shape=(n_t, n_l), units="rad", desc="relative joint angle histories")
        self.add_input("nodal_displacements", shape=(n_t, n_u), units=None,
                       desc="nodal displacements [u (m), v (m), psi (rad)] of every link in its own frame")
        self.add_input("c", shape=n_e, units="m", desc="outer-fibre distance of each element")
        self.add_input("failed", val=0.0, units=None, desc="1 if the simulation failed")
        self.add_output("stress", shape=(n_t, n_s), units="Pa",
                        desc="bending fibre stress history at every stress point (top/bottom of every node)")
        # end effector and deviation: theta of the same time, and the tip columns of U
        self._tip_columns = tip = self._ee_kinematics.tip.ravel()
        add_end_effector_outputs(self, n_t, 2, n_l, n_u, tip, self._deviation_mode)
        self.add_output("max_abs_stress", val=0.0, units="Pa", desc="maximum |stress| over time and points")

        sr = self._stress_map
        tt, pp = np.meshgrid(np.arange(n_t), np.arange(n_s), indexing="ij")
        row = (tt * n_s + pp)
        self.declare_partials("stress", "nodal_displacements", rows=np.repeat(row.ravel(), 6),
                              cols=(tt[..., None] * n_u + sr.dofs[pp]).ravel())
        self.declare_partials("stress", "c", rows=row.ravel(), cols=sr.element[pp].ravel())
        self.declare_partials("max_abs_stress", ["nodal_displacements", "c"])
        self.set_check_partial_options(wrt="*", method="cs")

    # ------------------------------------------------------------------ values
    def compute(self, inputs, outputs):
        if self._failed(inputs):
            self._failed_outputs(outputs)
        else:
            U, theta = inputs["nodal_displacements"], inputs["theta"]
            outputs["stress"] = self._stress_map.stresses(U, inputs["c"])
            outputs["end_effector"] = r = self._ee_kinematics.end_effector(theta, U)
            outputs["deviation"] = deviation(r, self._r_rigid, self._deviation_mode)
        dev, stress = outputs["deviation"], outputs["stress"]
        outputs["max_deviation"] = dev[_argmax_real(dev)]
        j = _argmax_real(np.abs(np.real(stress)).ravel())
        flat = stress.ravel()[j]
        outputs["max_abs_stress"] = flat if np.real(flat) >= 0 else -flat

    # ------------------------------------------------------------------ partials
    def compute_partials(self, inputs, partials):
        n_t, n_l, n_u, n_s = self._sizes
        if self._failed(inputs):
            self._failed_partials(partials)
            return
        U, theta, c = inputs["nodal_displacements"], inputs["theta"], inputs["c"]
        d_u, d_c = self._stress_map.partials(U, c)
        partials["stress", "nodal_displacements"] = d_u.ravel()
        partials["stress", "c"] = d_c.ravel()
        d_theta, d_tip = self._ee_kinematics.jacobians(theta, U)          # (n_t, 2, N), (n_t, 2, N, 3)
        d_tip = d_tip.reshape(n_t, 2, -1)
        partials["end_effector", "theta"] = d_theta.ravel()
        partials["end_effector", "nodal_displacements"] = d_tip.ravel()

        diff = self._ee_kinematics.end_effector(theta, U) - self._r_rigid
        if self._deviation_mode == "displacement":
            diff = diff - diff[0]
        set_deviation_partials(partials, diff, d_theta, d_tip, self._tip_columns, self._deviation_mode, n_l, n_u)

        stress = self._stress_map.stresses(U, c)
        j = _argmax_real(np.abs(np.real(stress)).ravel())
        t, p = divmod(j, n_s)
        sign = 1.0 if np.real(stress[t, p]) >= 0 else -1.0
        row_u = np.zeros((n_t, n_u))
        np.add.at(row_u[t], self._stress_map.dofs[p], sign * d_u[t, p])
        row_c = np.zeros(len(c))
        row_c[self._stress_map.element[p]] = sign * d_c[t, p]
        partials["max_abs_stress", "nodal_displacements"] = row_u.ravel()[None, :]
        partials["max_abs_stress", "c"] = row_c[None, :]
