"""Two spatial arms for demonstrations and tests (issue 12's examples, not yet case files):

* :func:`scara_arm`: two links in a horizontal plane, joint axes vertical, gravity along -z: the links
  move in their plane while gravity bends them out of it and twists link 1 (the paper's section and
  material, 0.4 m and 0.3 m links, a 2 kg elbow actuator and a 1 kg payload);
* :func:`articulated_arm`: base yaw, shoulder and elbow (a 0.3 m column, 0.5 m and 0.4 m links).

Every mode family is on by default (two bending modes in each plane, one axial, one torsion per link),
computed with the tip bodies attached: a bare shaft's first torsion mode (a quarter sine) represents the
static twist under a tip torque poorly (the SCARA's static sag is 5 % off with it, 2e-4 with the tip body
in the eigenproblem; tests/test_spatial_scara.py).
"""
from __future__ import annotations

import numpy as np

from .arm import Arm, Joint, TipBody, tube_link
from .dynamics import axis_rotation
from .simulate import JointCycloidal

E_AL, RHO_AL = 72.0e9, 2700.0
MODES = dict(n_bending_z=2, n_bending_y=2, n_axial=1, n_torsion=1, modes_include_attached=True)


def scara_arm(diameters_m=(0.05, 0.05, 0.04, 0.04), n_elements=2, modes=MODES, **options) -> Arm:
    d = np.asarray(diameters_m, dtype=float)
    l1 = tube_link(0.4, d[:2], n_elements, E_AL, RHO_AL, tip=TipBody(2.0, np.diag([2e-3, 2e-3, 2e-3])), **modes)
    l2 = tube_link(0.3, d[2:], n_elements, E_AL, RHO_AL, tip=TipBody(1.0, np.diag([1e-3, 1e-3, 1e-3])), **modes)
    return Arm((l1, l2), (Joint([0, 0, 1]), Joint([0, 0, 1])), gravity_m_s2=[0.0, 0.0, -9.81], **options)


def scara_motion(duration_s=0.4):
    return JointCycloidal((0.0, np.pi / 2), (np.pi / 2, -np.pi / 6), duration_s)


def articulated_arm(diameters_m=(0.06, 0.05, 0.05, 0.04, 0.04, 0.03), n_elements=2, modes=MODES, **options) -> Arm:
    d = np.asarray(diameters_m, dtype=float)
    up = axis_rotation([0.0, 1.0, 0.0], -np.pi / 2)          # base frame x -> global z: the column stands up
    column = tube_link(0.3, d[:2], n_elements, E_AL, RHO_AL, tip=TipBody(3.0, np.diag([5e-3, 5e-3, 5e-3])), **modes)
    upper = tube_link(0.5, d[2:4], n_elements, E_AL, RHO_AL, tip=TipBody(2.0, np.diag([2e-3, 2e-3, 2e-3])), **modes)
    fore = tube_link(0.4, d[4:], n_elements, E_AL, RHO_AL, tip=TipBody(1.0, np.diag([1e-3, 1e-3, 1e-3])), **modes)
    joints = (Joint([1, 0, 0], offset_rotation=up),          # yaw about the column (vertical)
              Joint([0, 0, 1]), Joint([0, 0, 1]))            # shoulder and elbow about horizontal axes
    return Arm((column, upper, fore), joints, gravity_m_s2=[0.0, 0.0, -9.81], **options)


def articulated_motion(duration_s=0.6):
    return JointCycloidal((0.0, -np.pi / 3, -np.pi / 3), (np.pi / 2, -np.pi / 2, np.pi / 4), duration_s)
