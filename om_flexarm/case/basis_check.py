"""The mode-count advisor (``om-flexarm simulate CASE --basis-check``, issue 22).

For every link of a case's arm at one design, root clamped, under the link's own weight and its tip body's
weight acting across the link (planar: along the link's -y; spatial: along -y and along -z in link axes, the
tip body's weight at its offset centre of mass), it compares the static tip deflection and tip rotation
(slope, and twist for a spatial link) of the link's reduced basis (the Galerkin solution in its modes and
static shapes) with the link's full finite-element solution; and it simulates the case once more with one more
normal mode per family of every link, reporting the change of the max deviation and of the max stress.  The
distributed weight is not a tip load, so even a static-corrected basis is not exact here: the numbers say how
far the kept normal modes are from enough.
"""
from __future__ import annotations

import numpy as np

from ..model.arm import STANDARD_GRAVITY
from ..model.dynamics import ArmDynamics
from ..model.spatial import fem
from ..model.spatial.dynamics import SpatialDynamics


def _reduced(phi, K, f):
    return phi @ np.linalg.solve(phi.T @ K @ phi, phi.T @ f)


def _relative(a, b):
    return float(abs(a - b) / abs(b)) if b != 0 else 0.0


def _row(link_number, load, K, phi, f, translation, rotation):
    full, red = np.linalg.solve(K, f), _reduced(phi, K, f)
    t_full, t_red = np.linalg.norm(full[translation]), np.linalg.norm(red[translation])
    r_full, r_red = np.linalg.norm(full[rotation]), np.linalg.norm(red[rotation])
    return {"link": link_number, "load": load, "coordinates": int(phi.shape[1]),
            "fe_tip_deflection_m": float(t_full), "basis_tip_deflection_m": float(t_red),
            "deflection_error": _relative(t_red, t_full),
            "fe_tip_rotation_rad": float(r_full), "basis_tip_rotation_rad": float(r_red),
            "rotation_error": _relative(r_red, r_full)}


def planar_basis_rows(case, diameters_m):
    """The static rows of every link of a planar case (its weight along -y)."""
    arm = case.arm(diameters_m)
    dyn = ArmDynamics(arm)
    rows = []
    for k, (link, inv, (mesh, K, _, q)) in enumerate(zip(arm.links, dyn.links, dyn.link_matrices)):
        n = mesh.n_free
        # the consistent load of the link's weight along -y: -g int rho A N_v dx (the Gauss points' mass weights)
        f = -STANDARD_GRAVITY * np.einsum("p,pf->f", q.w, q.S[:, 1, :])
        f[n - 2] -= STANDARD_GRAVITY * link.tip_mass_kg
        rows.append(_row(k + 1, "weight along -y", K, inv.modes.phi, f, [n - 2], [n - 1]))
    return rows


def spatial_basis_rows(case, diameters_m):
    """The static rows of every link of a spatial case (its weight along -y and along -z)."""
    arm = case.arm(diameters_m)
    dyn = SpatialDynamics(arm)
    rows = []
    for k, (link, inv) in enumerate(zip(arm.links, dyn.links)):
        if link.rigid:                 # no basis to check
            continue
        mesh = fem.LinkMesh(link.length_m, link.n_elements)
        K, _ = fem.link_matrices(mesh, link.youngs_modulus_Pa, link.shear_modulus_Pa, link.density_kg_m3,
                                 link.section_arrays)
        n, tip = K.shape[0], K.shape[0] - 6
        q = fem.link_quadrature(mesh, link.density_kg_m3, link.section_arrays)
        for axis, name in ((fem.V, "weight along -y"), (fem.W, "weight along -z")):
            f = -STANDARD_GRAVITY * np.einsum("p,pf->f", q.w, q.S[:, axis, :])
            force = np.zeros(3)
            force[axis] = -STANDARD_GRAVITY * link.tip.mass_kg
            f[tip:tip + 3] += force
            f[tip + 3:tip + 6] += np.cross(link.tip.offset_m, force)
            rows.append(_row(k + 1, name, K, inv.modes.phi, f, list(range(tip, tip + 3)),
                             list(range(tip + 3, tip + 6))))
    return rows


def basis_check(case, diameters_m=None, response=None) -> dict:
    """The advisor's numbers for ``case`` (its first task) at ``diameters_m`` (m; initial if None):
    ``{"static": [per link and load: FE and basis tip deflection and rotation, relative errors],
    "max_deviation_m", "one_more_mode_max_deviation_m", "deviation_change", and the same of the max stress}``.
    ``response``: the case's response at that design, if already simulated."""
    case = case.for_task(0) if case.tasks else case
    d = case.initial_diameters_m if diameters_m is None else np.asarray(diameters_m, dtype=float)
    rows = case.kind.basis_rows(case, d)         # the case's model kind (om_flexarm.case.kind)
    base = response if response is not None else case.simulate(d)
    more = case.kind.with_one_more_mode(case).simulate(d)
    return {"static": rows, "max_deviation_m": float(base.max_deviation_m),
            "one_more_mode_max_deviation_m": float(more.max_deviation_m),
            "deviation_change": _relative(more.max_deviation_m, base.max_deviation_m),
            "max_stress_Pa": float(base.max_abs_stress_Pa),
            "one_more_mode_max_stress_Pa": float(more.max_abs_stress_Pa),
            "stress_change": _relative(more.max_abs_stress_Pa, base.max_abs_stress_Pa)}
