"""The joint drives (Spong's flexible joints and the joint controller, :mod:`om_flexarm.model.joints`) on the
spatial equations of motion: the planar module :mod:`om_flexarm.model.kernel_joints` compiled once more, its
global names of the kind's functions (``eom``, ``workspace``) bound to the spatial kernel's, so that the drive's
equations are written once for both kinds.

:class:`SpatialDrivenArm` is the spatial counterpart of :class:`~om_flexarm.model.kernel_joints.DrivenArm` (the
same fields, ``arm`` a :class:`~om_flexarm.model.spatial.kernel.SpatialInvariants`): a class of its own, so that
the shared integrators (:mod:`om_flexarm.model.integrators`) resolve its equations by type.  ``rk4``,
``trapezoidal``, ``dirk`` and ``static_state`` are the planar module's functions of the same names.
"""
from __future__ import annotations

import collections
import types

from .. import integrators
from .. import kernel_joints as _planar
from . import kernel as _kernel
from .kernel import njit

# the drive's fields, as the planar DrivenArm's (one class per kind: the integrators dispatch on it)
SpatialDrivenArm = collections.namedtuple("SpatialDrivenArm", _planar.DrivenArm._fields)
SpatialDrivenArm.__doc__ = ("The spatial arm's invariants (``arm``) and its joint drives: the fields of "
                            ":class:`om_flexarm.model.kernel_joints.DrivenArm`.")


@njit(cache=True)
def _eom(arm, theta, eta, theta_dot, eta_dot, work):
    """The spatial :func:`~om_flexarm.model.spatial.kernel.eom` in the planar kernel's argument order."""
    _kernel.eom(arm, work, theta, eta, theta_dot, eta_dot)


# one namespace for every rebound function: the planar module's, its kind's functions replaced by the spatial ones
# and every rebound function by its spatial twin (numba resolves these names when it compiles, on first use)
_NAMES = dict(vars(_planar))
_NAMES.update(eom=_eom, workspace=_kernel.workspace)


def _on_spatial_equations(planar, name: str):
    """The compiled planar function ``planar`` with its globals from :data:`_NAMES`; ``name``: the compiled
    function's own name (its numba cache entry)."""
    fn = getattr(planar, "py_func", planar)     # without numba: the plain function
    rebound = types.FunctionType(fn.__code__, _NAMES, fn.__name__, fn.__defaults__, fn.__closure__)
    rebound.__qualname__ = name
    rebound.__doc__ = fn.__doc__
    return njit(cache=True)(rebound)


driven_workspace = _on_spatial_equations(_planar.driven_workspace, "spatial_driven_workspace")
_integrate = _on_spatial_equations(_planar._integrate, "spatial_driven_integrate")
_assemble = _on_spatial_equations(_planar._assemble, "spatial_driven_assemble")
_rates = _on_spatial_equations(_planar._rates, "spatial_driven_rates")
_forces = _on_spatial_equations(_planar._forces, "spatial_driven_forces")
_joint_torques = _on_spatial_equations(_planar._joint_torques, "spatial_driven_joint_torques")
_NAMES.update(driven_workspace=driven_workspace, _integrate=_integrate, _assemble=_assemble, _rates=_rates,
              _forces=_forces, _joint_torques=_joint_torques)

integrators.register(SpatialDrivenArm, _rates, _forces, _joint_torques)

rk4 = _on_spatial_equations(_planar.rk4, "spatial_driven_rk4")
trapezoidal = _on_spatial_equations(_planar.trapezoidal, "spatial_driven_trapezoidal")
dirk = _on_spatial_equations(_planar.dirk, "spatial_driven_dirk")
static_state = _on_spatial_equations(_planar.static_state, "spatial_driven_static_state")
