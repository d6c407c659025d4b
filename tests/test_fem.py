"""Finite elements against closed-form cantilever statics (Euler-Bernoulli, linear axial).

The assembled free-DOF stiffness of a clamped-free link, solved for a tip load, must give the classical
results exactly (cubic Hermite elements are nodally exact for end loads): tip deflection P L^3 / (3 E I),
tip slope P L^2 / (2 E I), axial tip displacement P L / (E A); a tip moment gives M L^2 / (2 E I) and
M L / (E I).  A uniformly distributed load q gives q L^4 / (8 E I) at the tip (consistent load vector).
"""
import numpy as np
import pytest

from om_flexarm.model.arm import Link
from om_flexarm.model.invariants import link_matrices
from om_flexarm.model.sections import GivenSection, Tube

E, L = 72e9, 0.6


def make_link(n_elements, section=None, **kw):
    sec = section if section is not None else GivenSection(7.0e-4, 1.6e-7, 0.025)
    props = sec.properties(n_elements) if isinstance(sec, GivenSection) else sec
    return Link(L, n_elements, E, 2700.0, props, **kw)


def tip_response(link, force):
    """Solve K u = f for a load vector on the tip's [u, v, psi]; returns the tip [u, v, psi]."""
    _, K, _, _ = link_matrices(link)
    f = np.zeros(K.shape[0])
    f[-3:] = force
    return np.linalg.solve(K, f)[-3:]


@pytest.mark.parametrize("n_el", [1, 2, 3, 8])
def test_cantilever_tip_force(n_el):
    sec = GivenSection(7.0e-4, 1.6e-7, 0.025)
    P = 123.0
    u, v, psi = tip_response(make_link(n_el, sec), [0.0, P, 0.0])
    EI = E * sec.second_moment_m4
    assert v == pytest.approx(P * L**3 / (3 * EI), rel=1e-12)
    assert psi == pytest.approx(P * L**2 / (2 * EI), rel=1e-12)
    assert u == pytest.approx(0.0, abs=1e-20)


@pytest.mark.parametrize("n_el", [1, 2, 5])
def test_cantilever_tip_moment_and_axial(n_el):
    sec = GivenSection(7.0e-4, 1.6e-7, 0.025)
    Mt, N = 17.0, 4.0e4
    u, v, psi = tip_response(make_link(n_el, sec), [N, 0.0, Mt])
    EI, EA = E * sec.second_moment_m4, E * sec.area_m2
    assert u == pytest.approx(N * L / EA, rel=1e-12)
    assert v == pytest.approx(Mt * L**2 / (2 * EI), rel=1e-12)
    assert psi == pytest.approx(Mt * L / EI, rel=1e-12)


def test_stepped_tube_tip_deflection(mcc_design):
    # two segments of different diameter (link 1 of Table 1's MCC design): unit-load method,
    # v_tip = int M m / EI dx with M = m = (L - x) P
    d = mcc_design.diameters_m[:2]
    props = Tube(0.1).properties(np.repeat(d, 2))
    link = Link(L, 4, E, 2700.0, props)
    P = 50.0
    I1, I2 = Tube(0.1).properties(d).second_moment_m4
    h = L / 2
    # int_0^h (L-x)^2 dx / I1 + int_h^L (L-x)^2 dx / I2
    v_exact = P / E * (((L**3 - (L - h) ** 3) / 3) / I1 + ((L - h) ** 3 / 3) / I2)
    psi_exact = P / E * (((L**2 - (L - h) ** 2) / 2) / I1 + ((L - h) ** 2 / 2) / I2)
    _, v, psi = tip_response(link, [0.0, P, 0.0])
    assert v == pytest.approx(v_exact, rel=1e-12)
    assert psi == pytest.approx(psi_exact, rel=1e-12)


def test_tube_section_formulas():
    D = 0.05
    t = 0.1 * D
    di = D - 2 * t
    p = Tube(0.1).properties([D])
    assert p.area_m2[0] == pytest.approx(np.pi / 4 * (D**2 - di**2), rel=1e-14)
    assert p.second_moment_m4[0] == pytest.approx(np.pi / 64 * (D**4 - di**4), rel=1e-14)
    assert p.fibre_distance_m[0] == pytest.approx(D / 2)


def test_consistent_mass_integrals():
    # fields the elements represent exactly and that respect the clamp: v = x^2 (psi = 2x) and u = x;
    # their kinetic-energy quadratic forms are int rho A x^4 dx = m L^4 / 5 and int rho A x^2 dx = m L^2 / 3
    n_el = 4
    sec = GivenSection(7.0e-4, 1.6e-7, 0.025)
    mesh, _, M, _ = link_matrices(make_link(n_el, sec))
    m_beam = 2700.0 * sec.area_m2 * L
    x = mesh.node_x[1:]
    bend = np.zeros(3 * n_el)
    bend[1::3] = x**2
    bend[2::3] = 2 * x
    assert bend @ M @ bend == pytest.approx(m_beam * L**4 / 5, rel=1e-12)
    ax = np.zeros(3 * n_el)
    ax[0::3] = x
    assert ax @ M @ ax == pytest.approx(m_beam * L**2 / 3, rel=1e-12)
    assert np.allclose(M, M.T)


def test_uniform_load_tip_deflection_converges():
    # consistent nodal loads of a uniform load q: Hermite elements are nodally exact, q L^4 / (8 E I)
    sec = GivenSection(7.0e-4, 1.6e-7, 0.025)
    q = 30.0
    for n_el in (1, 2, 4):
        mesh, K, _, quad = link_matrices(make_link(n_el, sec))
        f = np.einsum("p,pi->i", q * quad.dx, quad.S[:, 1, :])
        v = np.linalg.solve(K, f)[-2]
        assert v == pytest.approx(q * L**4 / (8 * E * sec.second_moment_m4), rel=1e-12)
