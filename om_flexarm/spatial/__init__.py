"""Spatial (3-D) dynamics core of om_flexarm: the paper's general formulation (eqs. 2-9 with p, r = 1, 2, 3
and 12-DOF beam elements).  numpy and scipy only; independent of the planar modules."""
