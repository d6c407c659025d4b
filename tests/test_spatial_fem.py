"""Spatial sections and 12-DOF elements against closed forms (independent numbers: beam theory)."""
import numpy as np
import pytest

from om_flexarm.model.spatial import arm as sa
from om_flexarm.model.spatial import fem
from om_flexarm.model.spatial import sections as sx

E, NU, RHO = 72e9, 0.33, 2700.0
G = E / (2 * (1 + NU))


def test_circular_tube_properties():
    D, w = 0.05, 0.1
    s = sx.CircularTube(D, w).section()
    d = D * (1 - 2 * w)
    assert s.area_m2 == pytest.approx(np.pi * (D**2 - d**2) / 4, rel=1e-14)
    assert s.iz_m4 == pytest.approx(np.pi * (D**4 - d**4) / 64, rel=1e-14)
    assert s.torsion_constant_m4 == pytest.approx(np.pi * (D**4 - d**4) / 32, rel=1e-14)
    assert s.n_points == 8 and s.point_labels[0] == "top" and s.point_labels[4] == "bottom"
    assert np.allclose(np.hypot(s.points_y_m, s.points_z_m), D / 2, rtol=1e-14)
    assert s.points_y_m[0] == D / 2 and s.points_y_m[4] == -D / 2


def test_rectangular_tube_properties():
    b, h, t = 0.04, 0.06, 0.003
    s = sx.RectangularTube(b, h, t).section()
    assert s.area_m2 == pytest.approx(2 * t * (b + h - 2 * t), rel=1e-13)
    assert s.iz_m4 == pytest.approx((b * h**3 - (b - 2 * t) * (h - 2 * t) ** 3) / 12, rel=1e-13)
    assert s.iy_m4 == pytest.approx((h * b**3 - (h - 2 * t) * (b - 2 * t) ** 3) / 12, rel=1e-13)
    am = (b - t) * (h - t)   # Bredt: tau = T / (2 A_m t) = T r_t / J
    assert s.torsion_shear_radius_m / s.torsion_constant_m4 == pytest.approx(1 / (2 * am * t), rel=1e-13)
    assert "top" in s.point_labels and "bottom" in s.point_labels and s.n_points == 8


@pytest.mark.parametrize("make, field", [
    (lambda: sx.CircularTube(-0.05), "outer_diameter_m"),
    (lambda: sx.CircularTube(0.05, 0.7), "wall_ratio"),
    (lambda: sx.CircularTube(0.05, 0.1, 6), "n_ring"),
    (lambda: sx.RectangularTube(0.04, 0.0, 0.003), "height_m"),
    (lambda: sx.RectangularTube(0.04, 0.06, 0.03), "wall_m"),
    (lambda: sx.GivenSection(1e-4, -1.0, 1e-8, 1e-8, 0.01, (("top", 0.01, 0.0),)).section(), "iy_m4"),
])
def test_bad_section_input_names_the_field(make, field):
    with pytest.raises(ValueError, match=field) as info:
        make()
    assert "\n" not in str(info.value)


def _cantilever(n_el, length=0.8):
    sec = sx.stack([sx.RectangularTube(0.04, 0.06, 0.003)] * n_el)
    mesh = fem.LinkMesh(length, n_el)
    K, _ = fem.link_matrices(mesh, E, G, RHO, sec)
    return mesh, sec, K


@pytest.mark.parametrize("n_el", [1, 3])
def test_element_tip_deflections_exact(n_el):
    L = 0.8
    mesh, sec, K = _cantilever(n_el, L)
    A, Iy, Iz, J = sec.A[0], sec.Iy[0], sec.Iz[0], sec.J[0]
    P, T = 1234.0, 56.0
    tip = slice(mesh.n_free - 6, mesh.n_free)
    cases = [
        (fem.V, P, {fem.V: P * L**3 / (3 * E * Iz), fem.RZ: P * L**2 / (2 * E * Iz)}),
        (fem.W, P, {fem.W: P * L**3 / (3 * E * Iy), fem.RY: -P * L**2 / (2 * E * Iy)}),
        (fem.U, P, {fem.U: P * L / (E * A)}),
        (fem.RX, T, {fem.RX: T * L / (G * J)}),
    ]
    for dof, load, expected in cases:
        f = np.zeros(mesh.n_free)
        f[mesh.n_free - 6 + dof] = load
        d = np.linalg.solve(K, f)[tip]
        for i in range(6):
            want = expected.get(i, 0.0)
            scale = max(abs(v) for v in expected.values())
            assert abs(d[i] - want) <= 1e-12 * scale, (dof, i, d[i], want)


def test_consistent_mass_totals():
    """Translational mass rho A L on u, v, w; polar mass inertia rho I_p L on rx (rigid-body modes)."""
    n_el, L = 3, 0.8
    sec = sx.stack([sx.CircularTube(0.05)] * n_el)
    k, m = fem.element_matrices(E, G, RHO, sec, L / n_el)
    full = np.zeros((6 * (n_el + 1),) * 2)
    for e in range(n_el):
        d = np.arange(6 * e, 6 * e + 12)
        full[np.ix_(d, d)] += m[e]
    for dof, want in ((fem.U, RHO * sec.A[0] * L), (fem.V, RHO * sec.A[0] * L), (fem.W, RHO * sec.A[0] * L),
                      (fem.RX, RHO * sec.Ip[0] * L)):
        r = np.zeros(full.shape[0])
        r[dof::6] = 1.0             # rigid unit translation (zero nodal rotations) or rigid unit twist
        assert r @ full @ r == pytest.approx(want, rel=1e-13)
    # the 1-element bending block equals the textbook rho A l / 420 matrix (v, rz)
    l = L / n_el
    ref = RHO * sec.A[0] * l / 420 * np.array([[156, 22 * l, 54, -13 * l], [22 * l, 4 * l**2, 13 * l, -3 * l**2],
                                               [54, 13 * l, 156, -22 * l], [-13 * l, -3 * l**2, -22 * l, 4 * l**2]])
    idx = [fem.V, fem.RZ, 6 + fem.V, 6 + fem.RZ]
    assert np.allclose(m[0][np.ix_(idx, idx)], ref, rtol=1e-13, atol=0)


def test_right_angle_frame_out_of_plane_tip_load():
    """L-shaped cantilever: link 1 along x (length a), link 2 along y (length b), tip load P along z.
    delta = P a^3 / (3 E I1) + P b^3 / (3 E I2) + P b^2 a / (G J1): bending of both links and the twist of
    link 1 under the torque P b (its bending slope about y does not move link 2, which lies along y)."""
    a, b, n1, n2, P = 0.7, 0.5, 3, 2, 250.0
    s1, s2 = sx.CircularTube(0.05).section(), sx.CircularTube(0.032, 0.15).section()
    nodes = np.vstack([np.c_[np.linspace(0, a, n1 + 1), np.zeros(n1 + 1), np.zeros(n1 + 1)],
                       np.c_[np.full(n2, a), np.linspace(0, b, n2 + 1)[1:], np.zeros(n2)]])
    elements = np.c_[np.arange(n1 + n2), np.arange(1, n1 + n2 + 1)]
    secs = sx.stack([s1] * n1 + [s2] * n2)
    ups = np.tile([0.0, 0.0, 1.0], (n1 + n2, 1))
    K = fem.frame_stiffness(nodes, elements, E, G, secs, ups)
    free = np.arange(6, K.shape[0])
    f = np.zeros(K.shape[0])
    f[-6 + 2] = P
    d = np.zeros(K.shape[0])
    d[free] = np.linalg.solve(K[np.ix_(free, free)], f[free])
    want = P * a**3 / (3 * E * s1.iy_m4) + P * b**3 / (3 * E * s2.iy_m4) + P * b**2 * a / (G * s1.torsion_constant_m4)
    assert abs(d[-6 + 2] / want - 1) < 1e-10


@pytest.mark.parametrize("make, field", [
    (lambda: sa.Joint([0, 0, 0]), "joint axis"),
    (lambda: sa.Joint(offset_rotation=np.diag([1, 1, -1])), "joint offset_rotation"),
    (lambda: sa.TipBody(-1.0), "tip mass_kg"),
    (lambda: sa.TipBody(1.0, [[1, 2, 0], [0, 1, 0], [0, 0, 1]]), "tip inertia_kg_m2"),
    (lambda: sa.TipBody(1.0, np.eye(3), [0, 1]), "tip offset_m"),
])
def test_bad_arm_input_names_the_field(make, field):
    with pytest.raises(ValueError, match=field) as info:
        make()
    assert "\n" not in str(info.value)


def test_bad_link_and_arm_input():
    tube = sx.CircularTube(0.05)
    with pytest.raises(ValueError, match="link length_m"):
        sa.Link(-0.6, (tube,), E, G, RHO)
    with pytest.raises(ValueError, match="link n_torsion"):
        sa.Link(0.6, (tube,), E, G, RHO, n_torsion=-1)
    link = sa.Link(0.6, (tube, tube), E, G, RHO)
    with pytest.raises(ValueError, match="arm joints"):
        sa.Arm((link, link), (sa.Joint(),))
    with pytest.raises(ValueError, match="arm gravity_m_s2"):
        sa.Arm((link,), (sa.Joint(),), gravity_m_s2=[0.0, -9.81])


def test_tube_link_maps_segments_to_elements():
    link = sa.tube_link(0.6, [0.05, 0.04], 4, E, RHO, wall_ratio=[0.1, 0.2], n_torsion=1)
    D = [s.points_y_m[0] * 2 for s in link.sections]
    assert D == [0.05, 0.05, 0.04, 0.04]
    assert link.sections[2] == sx.CircularTube(0.04, 0.2).section()
    assert link.shear_modulus_Pa == pytest.approx(E / 2.6) and link.n_torsion == 1
    mass = RHO * 0.15 * 2 * (sx.CircularTube(0.05).section().area_m2 + sx.CircularTube(0.04, 0.2).section().area_m2)
    assert link.structural_mass_kg == pytest.approx(mass, rel=1e-14)
    with pytest.raises(ValueError, match="n_elements"):
        sa.tube_link(0.6, [0.05, 0.04], 3, E, RHO)
    with pytest.raises(ValueError, match="wall_ratio"):
        sa.tube_link(0.6, [0.05, 0.04], 4, E, RHO, wall_ratio=[0.1, 0.1, 0.1])
