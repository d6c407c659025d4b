"""SpatialResponseRecovery: joint angles, nodal displacements and the design -> equivalent stresses and the 3-D
deviation of a spatial case (``[model] kind = "spatial"``).

The spatial form of :class:`~om_flexarm.components.ResponseRecovery`, a thin wrapper of
:class:`om_flexarm.model.spatial.nodal.NodalRecovery`:

* ``stress``: the von Mises equivalent stress ``sqrt(sigma^2 + 3 tau^2)`` at every ring point of both nodes
  of every element (``sigma = E (u' - y v'' - z w'')`` from axial force and biaxial bending, ``tau = G r_t
  rx'`` the torsional shear), labels ``L{k}E{e}N{n}-{point}``; the constraint histories compare it with the
  allowable (their lower rows, ``1 + s / s_allow``, are then never active);
* ``deviation``: the norm of the 3-D vector from the rigid path (the forward kinematics of the prescribed
  joint motion, computed once) to the flexible end effector.

The ring points and the shear radius scale with each segment's outer dimension D, so the input is ``D``, the
design vector (m; the planar component takes ``c = D / 2``): the outer dimensions, then the wall thicknesses
with free walls (a rectangle's Bredt shear radius depends on its wall; a given section on nothing).  Partials
are analytic and sparse (checked by complex step, ``set_check_partial_options``): per time point, each stress
depends on the 12 DOF of its element and on its segment's D (and t; none for a given section); the end effector on the joint angles and the tip nodes' six DOF (revolute Jacobian of the chain
of joints and tip rotations).  A failed simulation gives ``penalty_factor`` times the allowables and zero
partials, as the planar component.
"""
from __future__ import annotations

import numpy as np

from .response_recovery import RecoveryBase, _argmax_real, add_end_effector_outputs, set_deviation_partials


class SpatialResponseRecovery(RecoveryBase):
    """Von Mises stresses at every ring point and the end effector's 3-D deviation from the rigid path."""

    def initialize(self):
        super().initialize()
        self.options.declare("normal_stress", types=bool, default=False,
                             desc="also output the normal stress (the buckling and fatigue constraints)")

    def setup(self):
        case = self.options["case"]
        if not callable(getattr(case, "nodal_recovery", None)):      # a case with the spatial nodal recovery
            raise ValueError(f"{case.source}: SpatialResponseRecovery needs a spatial case (model.kind = 'spatial')")
        n_t, n_l, n_u, n_d = case.n_output_points, len(case.links), case.n_nodal_dofs, case.n_design_variables
        self._rec = rec = case.nodal_recovery()
        self._deviation_mode = case.simulation.deviation
        theta_ref = case.make_trajectory().joint_motion(case.time_grid_s)[0]
        self._r_rigid = rec.end_effector(np.asarray(theta_ref, dtype=float), np.zeros((n_t, n_u)))
        self.stress_labels = rec.labels
        n_s = rec.n_points
        self._sizes = (n_t, n_l, n_u, n_s, n_d)

        self.add_input("theta", shape=(n_t, n_l), units="rad", desc="relative joint angle histories")
        self.add_input("nodal_displacements", shape=(n_t, n_u), units=None,
                       desc="nodal displacements [u, v, w (m), rx, ry, rz (rad)] of every link in its own frame")
        self.add_input("D", val=case.initial_diameters_m, units="m", desc="outer dimension of each design segment")
        self.add_input("failed", val=0.0, units=None, desc="1 if the simulation failed")
        self.add_output("stress", shape=(n_t, n_s), units="Pa",
                        desc="von Mises equivalent stress history at every ring point of every node")
        self._tip = tip = rec.tip_columns.ravel()
        add_end_effector_outputs(self, n_t, 3, n_l, n_u, tip, self._deviation_mode)
        self.add_output("max_abs_stress", val=0.0, units="Pa", desc="maximum equivalent stress over time and points")

        tt, pp = np.meshgrid(np.arange(n_t), np.arange(n_s), indexing="ij")
        row = (tt * n_s + pp).ravel()
        self.declare_partials("stress", "nodal_displacements", rows=np.repeat(row, 12),
                              cols=(tt[..., None] * n_u + rec.dofs[pp]).ravel())
        tq, jj = np.meshgrid(np.arange(n_t), np.arange(len(rec.pair_point)), indexing="ij")
        self.declare_partials("stress", "D", rows=(tq * n_s + rec.pair_point[jj]).ravel(),
                              cols=rec.pair_column[jj].ravel())
        self.declare_partials("max_abs_stress", ["nodal_displacements", "D"])
        if self.options["normal_stress"]:
            self.add_output("normal_stress", shape=(n_t, n_s), units="Pa",
                            desc="normal stress (axial force and biaxial bending) at every ring point of every node")
            self.declare_partials("normal_stress", "nodal_displacements", rows=np.repeat(row, 12),
                                  cols=(tt[..., None] * n_u + rec.dofs[pp]).ravel())
            self.declare_partials("normal_stress", "D", rows=(tq * n_s + rec.pair_point[jj]).ravel(),
                                  cols=rec.pair_column[jj].ravel())
        self.set_check_partial_options(wrt="*", method="cs")

    def _diff(self, theta, U):
        diff = self._rec.end_effector(theta, U) - self._r_rigid
        return diff - diff[0] if self._deviation_mode == "displacement" else diff

    def compute(self, inputs, outputs):
        if self._failed(inputs):
            self._failed_outputs(outputs)
            if self.options["normal_stress"]:
                outputs["normal_stress"] = -outputs["stress"]         # penalty_factor allowables in compression
        else:
            U, theta = inputs["nodal_displacements"], inputs["theta"]
            sigma, _, outputs["stress"] = self._rec.stresses(U, inputs["D"])
            if self.options["normal_stress"]:
                outputs["normal_stress"] = sigma
            outputs["end_effector"] = self._rec.end_effector(theta, U)
            diff = self._diff(theta, U)
            outputs["deviation"] = np.sqrt(np.sum(diff**2, axis=1))
        dev, stress = outputs["deviation"], outputs["stress"]
        outputs["max_deviation"] = dev[_argmax_real(dev)]
        outputs["max_abs_stress"] = stress.ravel()[_argmax_real(stress.ravel())]

    def compute_partials(self, inputs, partials):
        n_t, n_l, n_u, n_s, n_d = self._sizes
        if self._failed(inputs):
            self._failed_partials(partials)
            return
        U, theta, D = inputs["nodal_displacements"], inputs["theta"], inputs["D"]
        rec = self._rec
        d_u, d_d = rec.equivalent_partials(U, D)
        partials["stress", "nodal_displacements"] = d_u.ravel()
        partials["stress", "D"] = d_d.ravel()
        if self.options["normal_stress"]:
            n_u_dofs, n_d_pairs = rec.normal_partials(U, D)
            partials["normal_stress", "nodal_displacements"] = np.broadcast_to(
                n_u_dofs, (n_t,) + n_u_dofs.shape).ravel()
            partials["normal_stress", "D"] = n_d_pairs.ravel()
        d_theta, d_tip = rec.end_effector_jacobians(theta, U)       # (n_t, 3, N), (n_t, 3, N, 6)
        d_tip = d_tip.reshape(n_t, 3, -1)
        partials["end_effector", "theta"] = d_theta.ravel()
        partials["end_effector", "nodal_displacements"] = d_tip.ravel()

        set_deviation_partials(partials, self._diff(theta, U), d_theta, d_tip, self._tip, self._deviation_mode,
                               n_l, n_u)

        stress = rec.stresses(U, D)[2]
        t, p = divmod(_argmax_real(stress.ravel()), n_s)
        row_u = np.zeros((n_t, n_u), dtype=d_u.dtype)
        np.add.at(row_u[t], rec.dofs[p], d_u[t, p])
        row_d = np.zeros(n_d, dtype=d_d.dtype)
        at_p = rec.pair_point == p
        row_d[rec.pair_column[at_p]] = d_d[t, at_p]
        partials["max_abs_stress", "nodal_displacements"] = row_u.ravel()[None, :]
        partials["max_abs_stress", "D"] = row_d[None, :]
