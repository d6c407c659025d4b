"""3-D stress recovery against beam theory: a cantilever under a combined tip load (P_y, P_z, N, T).

With every mode of every family kept the modal basis spans the finite-element solution, which is exact
for tip loads; at a node x the bending moments are P (L - x), so at ring point (y, z)
sigma = N / A - P_y (L - x) y / I_z - P_z (L - x) z / I_y, tau = T r_t / J, and von Mises
sqrt(sigma^2 + 3 tau^2)."""
import numpy as np

from om_flexarm.model.spatial import arm as sa
from om_flexarm.model.spatial import fem
from om_flexarm.model.spatial import sections as ss
from om_flexarm.model.spatial.dynamics import SpatialDynamics
from om_flexarm.model.spatial.recovery import stresses

E, G, RHO = 70e9, 26e9, 2700.0


def test_combined_tip_load_stresses():
    n_el, L = 3, 0.9
    link = sa.Link(L, (ss.RectangularTube(0.04, 0.06, 0.003),) * n_el, E, G, RHO, sa.TipBody(),
                   n_bending_z=2 * n_el, n_bending_y=2 * n_el, n_axial=n_el, n_torsion=n_el)
    dyn = SpatialDynamics(sa.Arm((link,), (sa.Joint(),)))
    inv = dyn.links[0]
    s = link.sections[0]
    mesh = fem.LinkMesh(L, n_el)
    K, M = fem.link_matrices(mesh, E, G, RHO, link.section_arrays)
    Py, Pz, Nx, T = 300.0, -200.0, 5000.0, 40.0
    load = np.zeros(mesh.n_free)
    load[-6:-2] = [Nx, Py, Pz, T]
    d = np.linalg.solve(K, load)
    phi = inv.modes.phi
    eta = phi.T @ M @ d                     # mass-normalised complete basis: d = phi eta
    assert np.allclose(phi @ eta, d, rtol=0, atol=1e-12 * np.abs(d).max())
    sigma, shear, eq = stresses(dyn, eta[None])
    y, z = np.array(s.points_y_m), np.array(s.points_z_m)
    for col, p in enumerate(inv.stress_points):
        x = mesh.node_x[p.node]
        i = s.point_labels.index(p.point)
        want = Nx / s.area_m2 - Py * (L - x) * y[i] / s.iz_m4 - Pz * (L - x) * z[i] / s.iy_m4
        tau = T * s.torsion_shear_radius_m / s.torsion_constant_m4
        assert abs(sigma[0, col] - want) <= 1e-9 * abs(Py * L * y.max() / s.iz_m4)
        assert abs(shear[0, col] - tau) <= 1e-9 * tau
        assert abs(eq[0, col] - np.sqrt(want**2 + 3 * tau**2)) <= 1e-9 * abs(Py * L * y.max() / s.iz_m4)
    labels = [p.label for p in inv.stress_points]
    assert labels[0] == "L1E1N0-top" and "L1E3N3-bottom" in labels and len(labels) == n_el * 2 * 8
