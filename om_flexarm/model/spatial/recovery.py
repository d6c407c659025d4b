"""Recovery of the constrained quantities from the integrated coordinates (section 2 of the paper, after eq. 9:
"nodal displacements ... by the modal transformation of eta_i; the element stresses ... by the
stress-displacement relations; the deviation ... the difference between the flexible and rigid models").

* Normal stress at every ring point (y, z) of the section at both nodes of every element, from that
  element's own shape functions (a node between two elements has one value from each side), from the
  axial force and biaxial bending: ``sigma = E (u' - y v'' - z w'')``;
* torsional shear ``tau = G r_t rx'`` (the largest over the section, r_t the section's shear radius; the
  shear from transverse forces is neglected, as beam theory's bending stress does);
* the equivalent stress, von Mises for the combined normal and shear stress: ``sqrt(sigma^2 + 3 tau^2)``;
* the end-effector deviation: the magnitude of the 3-D vector ``r_E(flexible) - r_E(rigid)``, the rigid
  position being the forward kinematics of the reference joint motion with every ``eta = 0``;
  ``deviation='displacement'`` subtracts both positions at t = 0.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .dynamics import SpatialDynamics


@dataclass
class SpatialResponse:
    """Time histories on the output grid ``t_s`` (SI units); stresses (n_t, n_points) in label order."""

    t_s: np.ndarray
    theta_rad: np.ndarray
    theta_dot_rad_s: np.ndarray
    eta: np.ndarray
    eta_dot: np.ndarray
    end_effector_m: np.ndarray
    rigid_end_effector_m: np.ndarray
    deviation_vector_m: np.ndarray
    deviation_m: np.ndarray
    stress_Pa: np.ndarray
    shear_Pa: np.ndarray
    equivalent_stress_Pa: np.ndarray
    stress_labels: tuple
    torques_Nm: np.ndarray
    frequencies_hz: list = field(default_factory=list)
    nodal_displacements: tuple = ()   # per link (n_t, n_nodes, 6): [u, v, w, rx, ry, rz] in link axes
    rhs_evaluations: int = 0
    wall_s: float = 0.0
    joints: object = None               # the drives' histories (om_flexarm.model.joints.JointHistories): flexible
                                        # joints or closed-loop driving; None otherwise

    @property
    def max_deviation_m(self) -> float:
        return float(np.max(self.deviation_m))

    @property
    def max_equivalent_stress_Pa(self) -> float:
        return float(np.max(self.equivalent_stress_Pa))


def stresses(dyn: SpatialDynamics, eta):
    """Normal, torsional shear and von Mises stresses (n_t, n_points) for modal histories (n_t, n_modes)."""
    eta = np.atleast_2d(eta)
    sig, tau = [], []
    for inv, sl in zip(dyn.links, dyn.eta_slices):
        q = eta[:, dyn.modal_slice(sl)]
        sig.append(q @ inv.sigma.T)
        tau.append(np.repeat(np.abs(q @ inv.tau.T), inv.n_ring, axis=1))
    sigma, shear = np.hstack(sig), np.hstack(tau)
    return sigma, shear, np.sqrt(sigma**2 + 3.0 * shear**2)


def nodal_displacements(dyn: SpatialDynamics, eta) -> tuple:
    out = []
    for inv, sl in zip(dyn.links, dyn.eta_slices):
        free = eta[:, dyn.modal_slice(sl)] @ inv.modes.phi.T
        out.append(np.concatenate([np.zeros((len(eta), 6)), free], axis=1).reshape(len(eta), -1, 6))
    return tuple(out)


def stress_labels(dyn: SpatialDynamics) -> tuple:
    return tuple(p.label for inv in dyn.links for p in inv.stress_points)


def recover(dyn: SpatialDynamics, t, theta, theta_dot, eta, eta_dot, torques, reference_theta,
            deviation="position", rhs_evaluations=0, wall_s=0.0) -> SpatialResponse:
    r_flex = dyn.end_effector(theta, eta)
    r_rigid = dyn.end_effector(reference_theta, np.zeros_like(eta))
    diff = r_flex - r_rigid
    if deviation == "displacement":
        diff = diff - diff[0]
    sigma, shear, eq = stresses(dyn, eta)
    return SpatialResponse(
        t_s=t, theta_rad=theta, theta_dot_rad_s=theta_dot, eta=eta, eta_dot=eta_dot, end_effector_m=r_flex,
        rigid_end_effector_m=r_rigid, deviation_vector_m=diff, deviation_m=np.linalg.norm(diff, axis=1),
        stress_Pa=sigma, shear_Pa=shear, equivalent_stress_Pa=eq, stress_labels=stress_labels(dyn),
        torques_Nm=torques, frequencies_hz=[inv.modes.frequencies_hz for inv in dyn.links],
        nodal_displacements=nodal_displacements(dyn, eta), rhs_evaluations=rhs_evaluations, wall_s=wall_s)
