"""The SCARA example (horizontal links, vertical joint axes, gravity along -z) at its L-shaped start pose:
the static out-of-plane sag of the end effector against the closed form of two Euler-Bernoulli cantilevers
under their weight and the tip bodies, plus the twist of link 1 under the moment of link 2's loads about
its axis:  delta = w1 a^4/(8 E I1) + F1 a^3/(3 E I1) + T1 a b/(G J1) + w2 b^4/(8 E I2) + m_t g b^3/(3 E I2),
F1 = (m_e + m_t) g + w2 b, T1 = w2 b^2/2 + m_t g b.  Then the example's motion runs with every family."""
import numpy as np

from om_flexarm.model.spatial import examples as ex
from om_flexarm.model.spatial import sections as ss
from om_flexarm.model.spatial.dynamics import SpatialDynamics
from om_flexarm.model.spatial.simulate import SimulationOptions, simulate

G0 = 9.81


def closed_form_sag():
    a, b, m_e, m_t = 0.4, 0.3, 2.0, 1.0
    s1, s2 = ss.CircularTube(0.05).section(), ss.CircularTube(0.04).section()
    E, G = ex.E_AL, ex.E_AL / 2.6
    w1, w2 = ex.RHO_AL * s1.area_m2 * G0, ex.RHO_AL * s2.area_m2 * G0
    F1, T1 = (m_e + m_t) * G0 + w2 * b, w2 * b**2 / 2 + m_t * G0 * b
    return (w1 * a**4 / (8 * E * s1.iy_m4) + F1 * a**3 / (3 * E * s1.iy_m4) + T1 * a * b / (G * s1.torsion_constant_m4)
            + w2 * b**4 / (8 * E * s2.iy_m4) + m_t * G0 * b**3 / (3 * E * s2.iy_m4))


def static_sag(arm):
    dyn = SpatialDynamics(arm)
    theta = np.asarray(ex.scara_motion().joint_motion(0.0)[0])
    eta = dyn.static_deflection(theta)
    return -(dyn.end_effector(theta, eta) - dyn.end_effector(theta, 0 * eta))[2], dyn


def test_static_sag_complete_modal_basis():
    """Every mode of 2-element links (a complete basis; Hermite elements are nodally exact): the closed form."""
    full = dict(n_bending_z=4, n_bending_y=4, n_axial=2, n_torsion=2)
    sag, _ = static_sag(ex.scara_arm(modes=full))
    assert abs(sag / closed_form_sag() - 1) < 1e-6, sag / closed_form_sag() - 1


def test_static_sag_with_the_example_modes_and_the_motion():
    sag, dyn = static_sag(ex.scara_arm())
    # 2 bending + 1 torsion modes with the tip bodies attached: 1.8e-4 (5 % with bare-link modes)
    assert abs(sag / closed_form_sag() - 1) < 1e-3, sag / closed_form_sag() - 1
    r = simulate(dyn, ex.scara_motion(), SimulationOptions(n_time_points=81, settle_time_s=0.1))
    assert np.isclose(r.deviation_vector_m[0, 2], -sag, rtol=1e-12)                 # starts at the static sag
    assert np.all(np.isfinite(r.deviation_m)) and r.max_deviation_m > sag
    assert r.shear_Pa.max() > 0.0 and np.all(r.equivalent_stress_Pa >= np.abs(r.stress_Pa) - 1e-6)


def test_articulated_example_runs_in_3d():
    """Base yaw, shoulder, elbow: the end effector leaves every coordinate plane; rigid path from the
    forward kinematics, flexible response finite and small, every family excited."""
    r = simulate(ex.articulated_arm(), ex.articulated_motion(), SimulationOptions(n_time_points=61))
    assert np.ptp(r.rigid_end_effector_m, axis=0).min() > 0.2
    assert 1e-5 < r.max_deviation_m < 1e-2
    kinds = [k for link in SpatialDynamics(ex.articulated_arm()).links for k in link.modes.kinds]
    amplitude = np.max(np.abs(r.eta), axis=0)
    for family in ("bending_z", "bending_y", "axial", "torsion"):
        assert max(a for a, k in zip(amplitude, kinds) if k == family) > 0.0
