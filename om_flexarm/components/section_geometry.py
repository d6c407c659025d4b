"""SectionGeometry: element outer diameters -> tube section properties, element masses and weight.

The design variables are the outer diameters of each link's segments (D11, D12, D21, ...; see
:mod:`om_flexarm.case`); every segment covers ``n_elements / n_diameters`` equal elements of its link.
For a tube with wall ``w D`` (:class:`om_flexarm.sections.Tube`):

    A = a_w D^2,   I = i_w D^4,   c = D / 2,   m_e = rho A L_e,   W = g sum_e m_e   (the paper's f, eq. 1)

with ``a_w = Tube.area_factor()`` and ``i_w = Tube.inertia_factor()``.  Partials are analytic and sparse.
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..model.arm import STANDARD_GRAVITY
from ..case import Case
from ..model.sections import Tube


class SectionGeometry(om.ExplicitComponent):
    """Tube section properties, element masses and the structural weight of the arm."""

    def initialize(self):
        self.options.declare("case", types=Case, desc="the validated case (links, materials, wall ratios)")
        self.options.declare("weight_gravity_m_s2", types=float, default=STANDARD_GRAVITY,
                             desc="acceleration that turns structural mass into weight (m/s^2)")

    def setup(self):
        case = self.options["case"]
        segment, area_f, inertia_f, mass_f = [], [], [], []
        start = 0
        for link in case.links:
            n_d = len(link.outer_diameters_m)
            per = link.n_elements // n_d
            tube = Tube(link.wall_ratio)
            element_length = link.length_m / link.n_elements
            segment += list(np.repeat(np.arange(start, start + n_d), per))
            area_f += [tube.area_factor()] * link.n_elements
            inertia_f += [tube.inertia_factor()] * link.n_elements
            mass_f += [link.density_kg_m3 * element_length * tube.area_factor()] * link.n_elements
            start += n_d
        self._segment = np.asarray(segment, dtype=int)
        self._area_f = np.asarray(area_f)
        self._inertia_f = np.asarray(inertia_f)
        self._mass_f = np.asarray(mass_f)          # m_e = mass_f * D^2
        n_d, n_e = case.n_design_variables, len(segment)

        self.add_input("D", val=case.initial_diameters_m, units="m",
                       desc="outer diameter of each design segment (D11, D12, D21, ...)")
        self.add_output("A", shape=n_e, units="m**2", desc="cross-section area of each element")
        self.add_output("I", shape=n_e, units="m**4", desc="second moment of area of each element")
        self.add_output("c", shape=n_e, units="m", desc="outer-fibre distance of each element (D/2)")
        self.add_output("element_mass", shape=n_e, units="kg", desc="structural mass of each element")
        self.add_output("weight", val=1.0, units="N", desc="structural weight of the arm (objective)")

        rows, cols = np.arange(n_e), self._segment
        for name in ("A", "I", "element_mass"):
            self.declare_partials(name, "D", rows=rows, cols=cols)
        self.declare_partials("c", "D", rows=rows, cols=cols, val=0.5)
        self.declare_partials("weight", "D")
        self.set_check_partial_options(wrt="*", method="cs")

    def compute(self, inputs, outputs):
        d = inputs["D"][self._segment]
        outputs["A"] = self._area_f * d**2
        outputs["I"] = self._inertia_f * d**4
        outputs["c"] = 0.5 * d
        outputs["element_mass"] = self._mass_f * d**2
        outputs["weight"] = self.options["weight_gravity_m_s2"] * np.sum(outputs["element_mass"])

    def compute_partials(self, inputs, partials):
        d = inputs["D"][self._segment]
        partials["A", "D"] = 2.0 * self._area_f * d
        partials["I", "D"] = 4.0 * self._inertia_f * d**3
        dm = 2.0 * self._mass_f * d
        partials["element_mass", "D"] = dm
        partials["weight", "D"] = self.options["weight_gravity_m_s2"] * np.bincount(
            self._segment, weights=dm, minlength=len(inputs["D"]))[np.newaxis, :]
