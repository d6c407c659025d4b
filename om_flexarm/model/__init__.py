"""The physics core: no OpenMDAO, no matplotlib, nothing from the case files.

Data flow (the paper's section 2): :mod:`sections` -> :mod:`fem` (beam elements of each link) ->
:mod:`modes` (clamped-free modal reduction) -> :mod:`invariants` (the per-design P and R arrays, eq. 8) ->
:mod:`dynamics` (Kane's equations, eqs. 2-9; :mod:`kernel` is its compiled twin) with a
:mod:`trajectory` -> :mod:`integration` (time integration) -> :mod:`recovery` (stresses, deviation).
"""
from .arm import Arm, Link
from .dynamics import ArmDynamics
from .integration import SimulationError, SimulationOptions, simulate_arm
from .recovery import Response
from .sections import GivenSection, SectionProperties, Tube
from .trajectory import (CartesianLineCycloidal, CartesianPath, JointCycloidal, JointFunctions,
                         UnreachablePathError, forward_kinematics)

__all__ = ["Arm", "ArmDynamics", "CartesianLineCycloidal", "CartesianPath", "GivenSection", "JointCycloidal",
           "JointFunctions", "Link", "Response", "SectionProperties", "SimulationError", "SimulationOptions",
           "Tube", "UnreachablePathError", "forward_kinematics", "simulate_arm"]
