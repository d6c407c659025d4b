"""Discretisation convergence of the paper case's maximum end-effector deviation (MCC design).

Comparisons are between discretisations (never with stored numbers):

* elements per link 2, 4, 8, 16 with the paper's modal basis (2 bending + 1 axial clamped-free modes);
* the full-order model (every FE DOF kept: 2 n bending and n axial modes) on 2, 4, 8 elements;
* modes per link growing towards the full basis.

Finding (see docs/verification.md): the full-order deviation is mesh-independent to 1e-5 already at 2
elements, the 3-mode model converges in elements to a value about 8 % lower, and adding clamped-free modes
closes that gap only slowly (the highest modes of any mesh carry the last few per cent).  The reason is
the concentrated moment and force that link 2 applies at the free end of link 1: the static tip
flexibilities of a clamped-free beam are sums over modes, sum phi_i(L)^2 / omega_i^2 = L^3 / (3 E I)
converges fast but sum phi_i'(L)^2 / omega_i^2 = L / (E I) (tip moment, tip slope) converges like 1/n,
which :func:`test_modal_tip_flexibilities` checks against the closed forms.
"""
import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.model.arm import Link
from om_flexarm.model.invariants import link_invariants
from om_flexarm.model.sections import GivenSection



@pytest.fixture(scope="module")
def max_deviation(case_with, mcc_design):
    """Maximum deviation of the MCC design in the horizontal reading with the given overrides."""
    def run(overrides, diameters=mcc_design.diameters_m):
        return fa.simulate(case_with(*overrides, reading="horizontal"), diameters).max_deviation_m
    return run


def elements(n):
    return [f"links.*.n_elements={n}"]


def modes(b, a):
    return [f"links.*.bending_modes={b}", f"links.*.axial_modes={a}"]


def test_elements_converge_with_the_paper_modes(max_deviation):
    d = [max_deviation(elements(n)) for n in (2, 4, 8)]
    assert abs(d[2] - d[1]) < abs(d[1] - d[0])
    assert d[0] == pytest.approx(d[2], rel=5e-3)          # 2 elements are within 0.5 % of 8
    assert d[1] == pytest.approx(d[2], rel=1e-3)


def test_full_order_model_is_mesh_independent(max_deviation):
    full2 = max_deviation(modes(4, 2))
    full4 = max_deviation(elements(4) + modes(8, 4))
    assert full2 == pytest.approx(full4, rel=1e-4)


def test_reduced_model_approaches_full_order_as_modes_grow(max_deviation):
    full = max_deviation(elements(4) + modes(8, 4))
    gaps = [abs(max_deviation(elements(4) + modes(b, 1)) - full) for b in (2, 6, 7)]
    assert gaps[0] < 0.12 * full                            # the paper's basis: within 12 %
    assert gaps[2] < gaps[1] < gaps[0]
    assert max_deviation(elements(4) + modes(8, 1)) == pytest.approx(full, rel=1e-3)   # axial modes 2-4: negligible


@pytest.mark.parametrize("n_el", [4, 8])
def test_modal_tip_flexibilities(n_el):
    # uniform cantilever, beam-only modes: tip-force deflection L^3/(3EI), tip-moment slope L/(EI)
    L, E = 0.6, 72e9
    sec = GivenSection(7.0e-4, 1.6e-7, 0.025)
    EI = E * sec.second_moment_m4
    link = Link(L, n_el, E, 2700.0, sec.properties(n_el), n_bending_modes=2 * n_el, n_axial_modes=0)
    inv = link_invariants(link)
    v, psi, w2 = inv.N_tip[1], inv.c_tip, inv.modes.omega_rad_s**2
    force_flex = np.cumsum(v**2 / w2)
    moment_flex = np.cumsum(psi**2 / w2)
    assert force_flex[-1] == pytest.approx(L**3 / (3 * EI), rel=1e-10)   # complete basis: exact
    assert moment_flex[-1] == pytest.approx(L / EI, rel=1e-10)
    assert force_flex[0] / force_flex[-1] > 0.96                        # first mode: 97 %
    assert 0.55 < moment_flex[0] / moment_flex[-1] < 0.65               # first mode: 61 % only
    assert moment_flex[1] / moment_flex[-1] < 0.85                      # two modes: still < 85 %


@pytest.mark.slow
def test_elements_2_to_16_and_full_order_8(max_deviation):
    d = [max_deviation(elements(n)) for n in (2, 4, 8, 16)]
    diffs = np.abs(np.diff(d))
    assert np.all(diffs[1:] <= diffs[:-1] + 1e-9)
    assert d[3] == pytest.approx(d[2], rel=1e-4)
    full = [max_deviation(elements(n) + modes(2 * n, n)) for n in (2, 4, 8)]
    assert max(full) - min(full) <= 1e-4 * full[0]


@pytest.mark.slow
def test_all_modes_of_eight_elements(max_deviation):
    full = max_deviation(elements(8) + modes(16, 8))
    gaps = [abs(max_deviation(elements(8) + modes(b, 1)) - full) / full for b in (2, 6, 10, 14, 16)]
    assert gaps[-1] < 1e-4
    assert gaps[0] > gaps[1] > gaps[2] > gaps[3]
