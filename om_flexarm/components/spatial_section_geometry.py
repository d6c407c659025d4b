"""SpatialSectionGeometry: the outer dimensions D of a spatial case's segments -> element areas, masses, weight.

Every section of a spatial case scales with its outer dimension D (tube: diameter; rectangular tube: height,
width ``aspect_ratio D``, wall ``wall_ratio D``), so ``A = a D^2`` with ``a`` the area of the section at
D = 1 m (:attr:`om_flexarm.case.spatial.SpatialLinkCase.area_factor`), ``m_e = rho A L_e`` and the paper's
objective ``W = g sum_e m_e``.  Partials are analytic and sparse (checked by complex step).
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..case import Case
from ..model.arm import STANDARD_GRAVITY


class SpatialSectionGeometry(om.ExplicitComponent):
    """Element areas and masses and the structural weight of a spatial arm."""

    def initialize(self):
        self.options.declare("case", types=Case, desc="the validated spatial case (SpatialCase)")
        self.options.declare("weight_gravity_m_s2", types=float, default=STANDARD_GRAVITY,
                             desc="acceleration that turns structural mass into weight (m/s^2)")

    def setup(self):
        case = self.options["case"]
        self._segment = np.concatenate(case.segments)
        self._area_f = np.concatenate([np.full(link.n_elements, link.area_factor) for link in case.links])
        self._mass_f = np.concatenate([np.full(link.n_elements, link.density_kg_m3 * link.area_factor
                                               * link.length_m / link.n_elements) for link in case.links])
        n_e = len(self._segment)
        self.add_input("D", val=case.initial_diameters_m, units="m", desc="outer dimension of each design segment")
        self.add_output("A", shape=n_e, units="m**2", desc="cross-section area of each element")
        self.add_output("element_mass", shape=n_e, units="kg", desc="structural mass of each element")
        self.add_output("weight", val=1.0, units="N", desc="structural weight of the arm (objective)")
        for name in ("A", "element_mass"):
            self.declare_partials(name, "D", rows=np.arange(n_e), cols=self._segment)
        self.declare_partials("weight", "D")
        self.set_check_partial_options(wrt="*", method="cs")

    def compute(self, inputs, outputs):
        d = inputs["D"][self._segment]
        outputs["A"] = self._area_f * d**2
        outputs["element_mass"] = self._mass_f * d**2
        outputs["weight"] = self.options["weight_gravity_m_s2"] * np.sum(outputs["element_mass"])

    def compute_partials(self, inputs, partials):
        d = inputs["D"][self._segment]
        partials["A", "D"] = 2.0 * self._area_f * d
        dm = 2.0 * self._mass_f * d
        partials["element_mass", "D"] = dm
        partials["weight", "D"] = self.options["weight_gravity_m_s2"] * np.bincount(
            self._segment, weights=dm, minlength=len(inputs["D"]))[np.newaxis, :]
