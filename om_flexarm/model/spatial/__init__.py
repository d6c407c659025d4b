"""Spatial (3-D) dynamics core of om_flexarm: the paper's general formulation (eqs. 2-9 with p, r = 1, 2, 3
and 12-DOF beam elements).  numpy and scipy (numba optional); independent of the planar modules.

Modules, in data-flow order: ``sections`` (cross-sections), ``fem`` (12-DOF elements, link assembly),
``modes`` (clamped-free modes per family), ``arm`` (links, joints, tip bodies, base; ``tube_link``),
``invariants`` (the paper's P and R arrays per design), ``dynamics`` (Kane's equations, numpy reference),
``kernel`` (the same, compiled), ``kernel_joints`` (the planar joint drives compiled on the spatial equations),
``simulate`` (driving, rk4 / solve_ivp, flexible joints and closed loop), ``recovery`` (stresses at the
ring points, von Mises, 3-D deviation), ``examples`` (SCARA, articulated arm), ``planar_case`` (today's
planar case files as spatial arms).  docs/spatial-core.md
summarises conventions and verification.
"""
