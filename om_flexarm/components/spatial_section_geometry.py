"""SpatialSectionGeometry: the design vector of a spatial case -> element areas, masses, weight (and wall margins).

The design vector ``D`` (m) holds the outer dimension of every designed segment (tube: diameter; rectangular
tube: height, width ``aspect_ratio D``) and, with ``[design] wall = "free"``, then the wall thickness t of
each (om_flexarm.case.spatial.SpatialCase).  Per element:

* fixed wall ratio (the paper): ``A = a D^2`` with ``a`` the area of the section at D = 1 m
  (:attr:`om_flexarm.case.spatial.SpatialLinkCase.area_factor`);
* free wall: ``A = pi t (D - t)`` (tube), ``A = 2 t (1 + aspect_ratio) D - 4 t^2`` (rectangle);
* a section given by its properties: its ``area_m2``, no design variable;

``m_e = rho A L_e`` and the paper's objective ``W = g sum_e m_e``.  With free walls the component also gives
``wall_margin = max_wall_ratio * side - t`` (m) per segment, side = D (tube) or min(1, aspect_ratio) D, linear in
the design: the group constrains it >= 0 so that every section stays valid.  Partials are analytic and sparse
(checked by complex step).
"""
from __future__ import annotations

import numpy as np
import openmdao.api as om

from ..case import Case
from ..model.arm import STANDARD_GRAVITY


class SpatialSectionGeometry(om.ExplicitComponent):
    """Element areas and masses and the structural weight of a spatial arm (and its wall margins)."""

    def initialize(self):
        self.options.declare("case", types=Case, desc="the validated spatial case (SpatialCase)")
        self.options.declare("weight_gravity_m_s2", types=float, default=STANDARD_GRAVITY,
                             desc="acceleration that turns structural mass into weight (m/s^2)")

    def setup(self):
        case = self.options["case"]
        d_col, t_col, area_f, mass_f, fixed_area, links = [], [], [], [], [], []
        for k, (link, seg, wall) in enumerate(zip(case.links, case.segments, case.wall_segments)):
            n = link.n_elements
            element_length = link.length_m / max(n, 1)         # a rigid link has no element
            if link.is_designed:
                d_col.append(seg)
                t_col.append(np.full(n, -1) if wall is None else wall)
                fixed_area.append(np.zeros(n))
            else:
                d_col.append(np.full(n, -1))
                t_col.append(np.full(n, -1))
                fixed_area.append(np.full(n, link.area_m2))
            area_f.append(np.full(n, link.area_factor if link.is_designed else 0.0))
            mass_f.append(np.full(n, link.density_kg_m3 * (link.area_factor if link.is_designed else 1.0)
                                  * element_length))
            links += [k] * n
        self._d, self._t = np.concatenate(d_col), np.concatenate(t_col)
        self._area_f, self._mass_f = np.concatenate(area_f), np.concatenate(mass_f)   # the fixed-ratio factors
        self._fixed_area = np.concatenate(fixed_area)
        self._density_length = np.concatenate([np.full(link.n_elements, link.density_kg_m3 * link.length_m
                                                       / max(link.n_elements, 1)) for link in case.links])
        self._ratio = np.flatnonzero((self._d >= 0) & (self._t < 0))      # elements at the fixed wall ratio
        self._free = np.flatnonzero(self._t >= 0)                         # elements with a free wall
        self._given = np.flatnonzero(self._d < 0)
        self._free_links = [(case.links[links[e]], e) for e in self._free]
        self._all_ratio = len(self._ratio) == len(self._d)
        n_e, n_d = len(self._d), case.n_design_variables
        self.add_input("D", val=case.initial_diameters_m, units="m",
                       desc="design vector: outer dimension of each design segment (then its wall thickness)")
        self.add_output("A", shape=n_e, units="m**2", desc="cross-section area of each element")
        self.add_output("element_mass", shape=n_e, units="kg", desc="structural mass of each element")
        self.add_output("weight", val=1.0, units="N", desc="structural weight of the arm (objective)")
        rows = np.concatenate([self._ratio, self._free, self._free])
        cols = np.concatenate([self._d[self._ratio], self._d[self._free], self._t[self._free]])
        self._order = np.argsort(rows, kind="stable")       # entries element by element (D before t)
        for name in ("A", "element_mass"):
            self.declare_partials(name, "D", rows=rows[self._order], cols=cols[self._order])
        self.declare_partials("weight", "D")
        if case.wall_free:
            n = case.n_outer_dimensions
            side = np.concatenate([np.full(len(link.outer_diameters_m), link.side_factor) for link in case.links])
            self._wall_k = case.design.max_wall_ratio * side
            self.add_output("wall_margin", shape=n, units="m",
                            desc="max_wall_ratio * smaller outer side - wall thickness, per segment (>= 0)")
            self.declare_partials("wall_margin", "D", rows=np.concatenate([np.arange(n), np.arange(n)]),
                                  cols=np.concatenate([np.arange(n), n + np.arange(n)]),
                                  val=np.concatenate([self._wall_k, -np.ones(n)]))
        self._n_outer = case.n_outer_dimensions
        self._n_d = n_d
        self.set_check_partial_options(wrt="*", method="cs")

    def _free_areas(self, x):
        """A, dA/dD, dA/dt of the free-wall elements."""
        out = [link.free_wall_area(x[self._d[e]], x[self._t[e]]) for link, e in self._free_links]
        if not out:
            return np.zeros((3, 0), dtype=x.dtype)
        return np.array(out).T

    def compute(self, inputs, outputs):
        x = inputs["D"]
        if self._all_ratio:            # every element at the fixed wall ratio: A = a D^2 (as before free walls)
            d = x[self._d]
            outputs["A"] = self._area_f * d**2
            outputs["element_mass"] = self._mass_f * d**2
        else:
            A = self._fixed_area.astype(x.dtype)
            mass = (self._mass_f * self._fixed_area).astype(x.dtype)
            d = x[self._d[self._ratio]]
            A[self._ratio] = self._area_f[self._ratio] * d**2
            mass[self._ratio] = self._mass_f[self._ratio] * d**2
            A_free = self._free_areas(x)[0]
            A[self._free] = A_free
            mass[self._free] = self._density_length[self._free] * A_free
            outputs["A"] = A
            outputs["element_mass"] = mass
        outputs["weight"] = self.options["weight_gravity_m_s2"] * np.sum(outputs["element_mass"])
        if "wall_margin" in outputs:
            n = self._n_outer
            outputs["wall_margin"] = self._wall_k * x[:n] - x[n:]

    def compute_partials(self, inputs, partials):
        x = inputs["D"]
        d = x[self._d[self._ratio]]
        dA_ratio = 2.0 * self._area_f[self._ratio] * d
        dm_ratio = 2.0 * self._mass_f[self._ratio] * d
        _, dA_dD, dA_dt = self._free_areas(x)
        rho_l = self._density_length[self._free]
        dA = np.concatenate([dA_ratio, dA_dD, dA_dt])[self._order]
        dm = np.concatenate([dm_ratio, rho_l * dA_dD, rho_l * dA_dt])[self._order]
        partials["A", "D"] = dA
        partials["element_mass", "D"] = dm
        cols = np.concatenate([self._d[self._ratio], self._d[self._free], self._t[self._free]])[self._order]
        partials["weight", "D"] = self.options["weight_gravity_m_s2"] * np.bincount(
            cols, weights=dm, minlength=self._n_d)[np.newaxis, :]
