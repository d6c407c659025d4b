"""The model kinds: everything that differs between a planar case and a spatial one, behind one interface.

A case's ``kind`` (:data:`PLANAR` for :class:`~om_flexarm.case.Case`, :data:`SPATIAL` for
:class:`~om_flexarm.case.spatial.SpatialCase`, chosen by ``[model] kind``) supplies

* the model: :meth:`ModelKind.model` (the dynamics of an arm), :meth:`ModelKind.dynamics` (of a design, within
  the work and memory budget) and :meth:`ModelKind.check_budget` (the budget estimates at the initial design);
* the simulation, :meth:`ModelKind.simulate`, whose response has one interface in both kinds
  (:class:`ResponseInterface`): ``constrained_stress_Pa`` (the planar fibre stress, the spatial von Mises stress),
  ``summary()``, ``check_validity()``, ``max_deviation_m``, ``max_abs_stress_Pa``;
* the exact derivatives, :meth:`ModelKind.sensitivities`, and why a case cannot have them
  (:meth:`ModelKind.exact_derivatives_refusal`); the design basis (:meth:`ModelKind.postures`: the static
  postures are planar);
* the design checks that read the sections (:meth:`ModelKind.critical_stresses` of local buckling) and the
  advisor's basis rows (:meth:`ModelKind.basis_rows`, :meth:`ModelKind.with_one_more_mode`).

The rest of the package asks ``case.kind`` and never tests which kind it is (tests/test_kinds.py greps for
such tests).  The layers above the case keep their own parts of a kind in one table each, keyed by
:attr:`ModelKind.name`: the components (``KIND_PARTS`` of :mod:`om_flexarm.components.arm_design_group`: section
geometry and response recovery) and the figures (``FIGURES`` of :mod:`om_flexarm.figures.arm_figures`).

Both kinds share one :class:`~om_flexarm.model.integration.SimulationOptions`, one
:class:`~om_flexarm.model.integration.SimulationError`, one step-by-step
:func:`~om_flexarm.model.integration.integrate` and one :class:`~om_flexarm.model.fem.LinkMesh`.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from typing import Protocol

import numpy as np

from ..model.arm import STANDARD_GRAVITY
from ..model.budget import checked_dynamics, checked_spatial_dynamics
from ..model.buckling import planar_critical_stresses, spatial_critical_stresses
from ..model.dynamics import ArmDynamics
from ..model.integration import FIXED_STEP, fixed_substeps, simulate_arm
from ..model.postures import posture_response
from ..model.recovery import VALIDITY_LIMIT, require_small_deformation
from ..model.sensitivity import simulate_with_sensitivities
from ..model.spatial.dynamics import SpatialDynamics
from ..model.spatial.recovery import SpatialResponse
from ..model.spatial.sensitivity import simulate_with_sensitivities as spatial_sensitivities
from ..model.spatial.simulate import fixed_substeps as spatial_fixed_substeps
from ..model.spatial.simulate import simulate as spatial_simulate
from .basis_check import planar_basis_rows, spatial_basis_rows
from .schema import CaseError


class ResponseInterface(Protocol):
    """What every kind's response offers (the planar :class:`~om_flexarm.model.recovery.Response`, the spatial
    :class:`SpatialCaseResponse`)."""

    t_s: np.ndarray
    theta_rad: np.ndarray
    deviation_m: np.ndarray
    torques_Nm: np.ndarray
    stress_labels: tuple
    nodal_displacements: tuple
    weight_N: float

    @property
    def constrained_stress_Pa(self) -> np.ndarray: ...       # (n_t, n_points): what the stress constraint bounds

    @property
    def max_deviation_m(self) -> float: ...

    @property
    def max_abs_stress_Pa(self) -> float: ...

    def summary(self) -> dict: ...

    def check_validity(self, limit: float = VALIDITY_LIMIT) -> "ResponseInterface": ...


@dataclass
class SpatialCaseResponse(SpatialResponse):
    """A spatial case's response: the core's :class:`SpatialResponse` with the weight and the summary of the
    planar ``Response`` (``max_abs_stress_Pa`` there is the largest von Mises equivalent stress)."""

    weight_N: float = 0.0
    link_lengths_m: tuple = ()

    @property
    def constrained_stress_Pa(self) -> np.ndarray:
        """The stress the constraint bounds: the von Mises equivalent stress at every ring point."""
        return self.equivalent_stress_Pa

    @property
    def deformation_ratio(self) -> float:
        """The largest elastic deformation over the task: max over links, nodes and time of the nodal
        displacement (3-D) over its link's length, and of the nodal rotations (rad)."""
        worst = 0.0
        for d, length in zip(self.nodal_displacements, self.link_lengths_m):
            if d.shape[1] < 2:            # a rigid link: its joint's node only, nothing deforms
                continue
            worst = max(worst, float(np.max(np.linalg.norm(d[..., :3], axis=-1))) / length,
                        float(np.max(np.abs(d[..., 3:]))))
        return worst

    def check_validity(self, limit: float = VALIDITY_LIMIT) -> "SpatialCaseResponse":
        """This response, or :class:`ValidityError` beyond the small-deformation range (as the planar one)."""
        return require_small_deformation(self, limit)

    @property
    def time_of_max_deviation_s(self) -> float:
        return float(self.t_s[int(np.argmax(self.deviation_m))])

    @property
    def max_abs_stress_Pa(self) -> float:
        return float(np.max(self.equivalent_stress_Pa))

    @property
    def critical_stress_point(self) -> str:
        j = int(np.argmax(self.equivalent_stress_Pa)) % self.equivalent_stress_Pa.shape[1]
        return self.stress_labels[j]

    def summary(self) -> dict:
        return {"weight_N": self.weight_N, "max_deviation_m": self.max_deviation_m,
                "time_of_max_deviation_s": self.time_of_max_deviation_s,
                "max_abs_stress_Pa": self.max_abs_stress_Pa, "critical_stress_point": self.critical_stress_point,
                "max_abs_normal_stress_Pa": float(np.max(np.abs(self.stress_Pa))),
                "max_shear_stress_Pa": float(np.max(self.shear_Pa)),
                "max_abs_torque_Nm": [float(v) for v in np.max(np.abs(self.torques_Nm), axis=0)],
                "frequencies_hz": [[float(f) for f in link] for link in self.frequencies_hz],
                "coordinates_per_link": [len(link) for link in self.frequencies_hz],
                "n_time_points": int(len(self.t_s)), "rhs_evaluations": self.rhs_evaluations, "wall_s": self.wall_s,
                **({} if self.joints is None else self.joints.summary())}


def _design(case, diameters_m):
    return case.initial_diameters_m if diameters_m is None else np.asarray(diameters_m, dtype=float)


class ModelKind:
    """One model kind's side of every question the package asks of a case (the module docstring)."""

    name: str = ""                    # the case file's [model] kind
    stress_quantity: str = ""          # what the constrained stress is, in words (figure titles)
    exact_integrators: tuple = ()      # the integrators that have exact derivatives (compiled kernel)

    def __repr__(self) -> str:
        return f"<model kind {self.name!r}>"

    # ------------------------------------------------------------------ the model and its budget
    def model(self, arm):
        """The dynamics of ``arm`` (its modes and invariants), without the budget check."""
        raise NotImplementedError

    def dynamics(self, case, diameters_m=None):
        """The dynamics of ``case`` at ``diameters_m`` (m; initial if None), refused
        (:class:`om_flexarm.BudgetError`) when its simulation would exceed the work or memory budget."""
        raise NotImplementedError

    def check_budget(self, case) -> None:
        """Refuse (:class:`om_flexarm.BudgetError`) a case whose simulation at the initial design would exceed
        the work or memory budget (:mod:`om_flexarm.model.budget`), before anything is integrated."""
        raise NotImplementedError

    # ------------------------------------------------------------------ simulation and derivatives
    def simulate(self, case, diameters_m=None, dynamics=None) -> ResponseInterface:
        """The response of the case's (first) task at ``diameters_m`` (m; initial if None); ``dynamics``: the
        model of that design if already built (:meth:`dynamics`).  A failed integration is a
        :class:`~om_flexarm.model.integration.SimulationError`."""
        raise NotImplementedError

    def sensitivities(self, case, diameters_m, response, dynamics=None):
        """The exact :class:`~om_flexarm.model.sensitivity.Sensitivities` of ``response`` (the case's at
        ``diameters_m``) with respect to the design vector."""
        raise NotImplementedError

    def exact_derivatives_refusal(self, case) -> str:
        """Why ``case`` cannot have exact derivatives, in one line naming the setting; '' when it can."""
        sim = case.simulation
        if sim.integrator not in self.exact_integrators or sim.kernel != "compiled":
            got = (f"{sim.integrator!r}" if sim.integrator not in self.exact_integrators else
                   f"kernel {sim.kernel!r}")
            return (f"{case.source}: simulation.integrator: derivatives 'exact' need the compiled "
                    f"{' or '.join(self.exact_integrators)} integrator (simulation.kernel = 'compiled'), got {got}")
        return ""

    def postures(self, case, diameters_m, method: str) -> ResponseInterface:
        """The response of the conventional static or quasi-static ``method`` (:mod:`om_flexarm.model.postures`)."""
        raise NotImplementedError

    def check_method(self, case, method: str) -> None:
        """A one-line CaseError when the design basis ``method`` ('dynamic' or a posture method) does not apply."""

    # ------------------------------------------------------------------ checks that read the sections
    def critical_stresses(self, case, design_m) -> np.ndarray:
        """The local-buckling stress of every stress point (:func:`om_flexarm.model.buckling.critical_stresses`)."""
        raise NotImplementedError

    def basis_rows(self, case, diameters_m) -> list:
        """The advisor's static rows of every link (:func:`om_flexarm.case.basis_check.basis_check`)."""
        raise NotImplementedError

    def with_one_more_mode(self, case):
        """The case with one more normal mode in every family of every link (within what the mesh has)."""
        raise NotImplementedError


class PlanarKind(ModelKind):
    """The planar model (:mod:`om_flexarm.model`): the paper's arm of 3-DOF beam elements in one plane."""

    name = "planar"
    stress_quantity = "stress"
    exact_integrators = FIXED_STEP

    def model(self, arm):
        return ArmDynamics(arm)

    def dynamics(self, case, diameters_m=None):
        return checked_dynamics(case.arm(diameters_m), case.make_trajectory(), case.output_options)

    def check_budget(self, case) -> None:
        checked_dynamics(case.arm(), case.make_trajectory(), case.output_options, None, fixed_substeps)

    def simulate(self, case, diameters_m=None, dynamics=None):
        arm = case.arm(diameters_m) if dynamics is None else dynamics.arm
        return simulate_arm(arm, case.make_trajectory(), case.output_options, dynamics=dynamics)

    def sensitivities(self, case, diameters_m, response, dynamics=None):
        d = np.asarray(diameters_m, dtype=float)
        return simulate_with_sensitivities(case.arm(d), case.make_trajectory(), case.section_tangents(d),
                                           case.output_options, dynamics=dynamics, response=response)[1]

    def exact_derivatives_refusal(self, case) -> str:
        if case.joints or case.simulation.driving == "closed-loop":
            return (f"{case.source}: links.*.joint_stiffness_Nm_rad: derivatives 'exact' need rigid joints without "
                    f"rotors and driving 'prescribed' or 'torque' (the joint drives' partials are finite differences: "
                    f"'fd-partials' or 'fd-totals')")
        return super().exact_derivatives_refusal(case)

    def postures(self, case, diameters_m, method: str):
        return posture_response(case.arm(np.asarray(diameters_m, dtype=float)), case.make_trajectory(),
                                case.simulation.n_time_points, method, case.simulation.deviation)

    def critical_stresses(self, case, design_m):
        return planar_critical_stresses(case, design_m)

    def basis_rows(self, case, diameters_m):
        return planar_basis_rows(case, diameters_m)

    def with_one_more_mode(self, case):
        links = tuple(dataclasses.replace(link, n_bending_modes=min(link.n_bending_modes + 1, 2 * link.n_elements),
                                          n_axial_modes=min(link.n_axial_modes + 1, link.n_elements))
                      for link in case.links)
        return dataclasses.replace(case, links=links)


class SpatialKind(ModelKind):
    """The spatial model (:mod:`om_flexarm.model.spatial`): 12-DOF beams, any joint axes, von Mises stresses."""

    name = "spatial"
    stress_quantity = "von Mises stress"
    exact_integrators = FIXED_STEP      # rk4, trapezoidal, esdirk4: the lanes tangent (model.spatial.kernel_tangent)

    def model(self, arm):
        return SpatialDynamics(arm)

    def dynamics(self, case, diameters_m=None):
        return checked_spatial_dynamics(case.arm(diameters_m), case.make_trajectory(), case.output_options,
                                        SpatialDynamics, None, spatial_fixed_substeps)

    def check_budget(self, case) -> None:
        self.dynamics(case)

    def simulate(self, case, diameters_m=None, dynamics=None):
        arm = case.arm(diameters_m) if dynamics is None else dynamics.arm
        r = spatial_simulate(arm if dynamics is None else dynamics, case.make_trajectory(), case.output_options)
        return SpatialCaseResponse(**{f.name: getattr(r, f.name) for f in fields(SpatialResponse)},
                                   weight_N=arm.structural_mass_kg * STANDARD_GRAVITY,
                                   link_lengths_m=tuple(link.length_m for link in case.links))

    def sensitivities(self, case, diameters_m, response, dynamics=None):
        d = np.asarray(diameters_m, dtype=float)
        return spatial_sensitivities(case.arm(d), case.make_trajectory(), case.section_tangents(d),
                                     case.output_options, response=response, dynamics=dynamics)[1]

    def exact_derivatives_refusal(self, case) -> str:
        if case.joints or case.simulation.driving == "closed-loop":
            return PLANAR.exact_derivatives_refusal(case)        # the joint drives' partials: finite differences
        if case.wall_free:
            return f"{case.source}: design.wall: derivatives 'exact' need the fixed wall ratio ('ratio'), got 'free'"
        return super().exact_derivatives_refusal(case)

    def check_method(self, case, method: str) -> None:
        if method != "dynamic":
            raise CaseError(f"{case.source}: method: expected 'dynamic' for a spatial case (the posture methods are "
                            f"planar), got {method!r}")

    def postures(self, case, diameters_m, method: str):
        self.check_method(case, method)
        raise CaseError(f"{case.source}: method: expected a posture method, got {method!r}")

    def critical_stresses(self, case, design_m):
        return spatial_critical_stresses(case, design_m)

    def basis_rows(self, case, diameters_m):
        return spatial_basis_rows(case, diameters_m)

    def with_one_more_mode(self, case):
        links = []
        for link in case.links:
            n = link.n_elements
            links.append(dataclasses.replace(
                link, bending_z_modes=min(link.bending_z_modes + 1, 2 * n),
                bending_y_modes=min(link.bending_y_modes + 1, 2 * n), axial_modes=min(link.axial_modes + 1, n),
                torsion_modes=min(link.torsion_modes + 1, n)))
        return dataclasses.replace(case, links=tuple(links))


PLANAR = PlanarKind()
SPATIAL = SpatialKind()
KINDS = {kind.name: kind for kind in (PLANAR, SPATIAL)}


class HasKind:
    """What a case class takes from its kind by name, for scripts written before :mod:`om_flexarm.case.kind`."""

    @property
    def is_spatial(self) -> bool:
        """A spatial case (``[model] kind = "spatial"``); the package itself asks ``case.kind``."""
        return self.kind is SPATIAL
