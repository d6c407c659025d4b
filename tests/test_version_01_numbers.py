"""The 0.2 redesign keeps every number of 0.1: max deviation and max |stress| of both readings of the
paper's case at the 50 mm start and at each Table 1 design.

Why pinned values are right here: 0.1 (commit 3c68951) verified these responses against independent
numbers (closed forms, energy, a peer code, the rigid limit: docs/verification.md); the layering of 0.2
(subpackages, the recovery component, the typed kernel) must change no number, so the values below were
computed with 0.1's code and are required to 1e-10 relative (issue 9).
"""
import numpy as np
import pytest

import om_flexarm as fa
from om_flexarm.reproduction import PAPER_TABLE1

V01 = {   # (max deviation m, max |stress| Pa) computed by om_flexarm 0.1
    ("vertical", "50mm"): (0.001508167625400055, 8624228.425246555),
    ("vertical", "KS-10"): (0.0007468629262175979, 5835952.094902816),
    ("vertical", "KS-30"): (0.0011236389915305202, 8494236.48187874),
    ("vertical", "KS-50"): (0.0011254983221773108, 8894969.835201973),
    ("vertical", "MCC"): (0.0012623456391817678, 9295102.70901914),
    ("horizontal", "50mm"): (0.0008846314324925592, 5981501.155734403),
    ("horizontal", "KS-10"): (0.0003717436374028025, 4126614.1485861586),
    ("horizontal", "KS-30"): (0.0005440563476412295, 6010117.600485086),
    ("horizontal", "KS-50"): (0.0005149084581960341, 6287625.030383261),
    ("horizontal", "MCC"): (0.0006101416958255386, 6556951.370546028),
}


RK4 = ('simulation.integrator="rk4"', "simulation.max_step_s=1e-4")   # 0.1's integrator (since 0.2: esdirk4)


@pytest.mark.parametrize("reading, design", sorted(V01))
def test_numbers_of_version_01_are_unchanged(reading, design, case_with):
    case = case_with(*RK4, reading=reading)
    d_mm = [50.0] * 4 if design == "50mm" else PAPER_TABLE1[design][1]
    r = fa.simulate(case, np.asarray(d_mm) * 1e-3)
    deviation, stress = V01[reading, design]
    assert r.max_deviation_m == pytest.approx(deviation, rel=1e-10)
    assert r.max_abs_stress_Pa == pytest.approx(stress, rel=1e-10)
