"""The work and memory of a simulation, estimated before it starts, against a budget.

:func:`checked_dynamics` runs first in :func:`om_flexarm.model.integration.simulate_arm`.  It estimates,
from the sizes alone (no eigensolve), the memory of the output histories and of their recovery, refuses
above the budget, then builds the arm's dynamics, counts the fixed steps the integrator will take (from
the duration, ``simulation.max_step_s`` and the stiffest coupled frequency, as the integrator does) and
refuses again if the steps, or the memory they need, exceed the budget.  A run estimated to take longer
than a warning threshold warns (:class:`LongRunWarning`) before it starts.

The budget (environment variables, read at every call, so that they can be set for one run):

* ``OM_FLEXARM_MAX_MEMORY_BYTES``: default 4 GiB (``4294967296``), the estimated peak memory of one
  simulation and of the arrays an optimisation keeps of it;
* ``OM_FLEXARM_MAX_STEPS``: default 20 000 000 fixed integration steps (rk4: 4 right-hand sides each);
* ``OM_FLEXARM_WARN_SECONDS``: default 30, the estimated wall time above which a run warns.

A spatial simulation (:func:`om_flexarm.model.spatial.simulate.simulate`) goes through the same check
(:func:`checked_spatial_dynamics`), with the spatial model's sizes (6 DOF per node, every stress point of both
nodes of every element, the drive sampled at every half step at once) and the same limits and wording.

A refusal is a :class:`BudgetError` (a :class:`ModelLimitError`, one of the model failures that take the
``on_failure`` path during an optimisation, ``om_flexarm.components.arm_simulation.MODEL_FAILURES``), one line naming the keys that drive the
estimate, the estimate and the budget.  The estimates are orders of magnitude (within a factor of ~2 of
the measured peak for the cases in ``tests/test_budget.py``), not promises.
"""
from __future__ import annotations

import dataclasses
import math
import os
import warnings
from dataclasses import dataclass

import numpy as np

from .dynamics import ArmDynamics

DEFAULT_MAX_MEMORY_BYTES = 4 * 1024 ** 3
DEFAULT_MAX_STEPS = 20_000_000
DEFAULT_WARN_SECONDS = 30.0
ENV_MEMORY, ENV_STEPS, ENV_WARN = "OM_FLEXARM_MAX_MEMORY_BYTES", "OM_FLEXARM_MAX_STEPS", "OM_FLEXARM_WARN_SECONDS"
SCIPY_EXPLICIT_STABILITY = 3.0     # omega h of SciPy's explicit methods at their stability limit (about)
IMPLICIT_SCIPY = ("LSODA", "BDF", "Radau")
# right-hand sides per step of the compiled fixed-step integrators (every name of integration.FIXED_STEP)
RHS_PER_STEP = {"rk4": 4, "trapezoidal": 3, "esdirk4": 6}


class ModelLimitError(RuntimeError):
    """A case asks for more than the model can honour (a budget, or the small-deformation range)."""


class BudgetError(ModelLimitError):
    """The simulation would exceed the work or memory budget; one line naming the keys and the estimate."""


class LongRunWarning(UserWarning):
    """The simulation is estimated to take long (above ``OM_FLEXARM_WARN_SECONDS``)."""


def _limit(name: str, default: float) -> float:
    text = os.environ.get(name, "").strip()
    if not text:
        return default
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise BudgetError(f"{name}: expected a positive number, got {text[:40]!r}")
    return value


def budget() -> dict:
    """The budget in force: ``max_memory_bytes``, ``max_steps``, ``warn_seconds``."""
    return {"max_memory_bytes": _limit(ENV_MEMORY, DEFAULT_MAX_MEMORY_BYTES),
            "max_steps": _limit(ENV_STEPS, DEFAULT_MAX_STEPS),
            "warn_seconds": _limit(ENV_WARN, DEFAULT_WARN_SECONDS)}


@dataclass(frozen=True)
class Estimate:
    steps: float            # fixed integration steps (0: not estimated, SciPy's implicit methods)
    memory_bytes: float     # estimated peak memory of the simulation and its recovery
    seconds: float          # estimated wall time (order of magnitude)
    n_state: int


def _sizes(arm, options):
    n_links = len(arm.links)
    n_modes = sum(link.n_coordinates for link in arm.links)
    n_state = 2 * n_modes if options.driving == "prescribed" else 2 * (n_links + n_modes)
    if getattr(arm, "joints", ()) or options.driving == "closed-loop":   # joint drives: motor sides, PID integrals
        n_state = 2 * (3 * n_links + n_modes)
    n_u = sum(3 * (link.n_elements + 1) for link in arm.links)
    n_s = sum(4 * link.n_elements for link in arm.links)
    n_free = max(3 * link.n_elements + 3 for link in arm.links)
    return n_links, n_modes, n_state, n_u, n_s, n_free


def spatial_sizes(arm, options):
    """The sizes of a spatial arm (:class:`om_flexarm.model.spatial.arm.Arm`) as :func:`_sizes` gives a planar
    one's: 6 DOF per node, stresses at every stress point of both nodes of every element."""
    n_links = len(arm.links)
    n_modes = sum(link.n_coordinates for link in arm.links)
    n_state = 2 * n_modes if options.driving == "prescribed" else 2 * (n_links + n_modes)
    n_u = sum(6 * (link.n_elements + 1) for link in arm.links)
    n_s = sum(2 * link.n_elements * link.sections[0].n_points for link in arm.links if link.n_elements)  # rigid: 0
    n_free = max(6 * link.n_elements + 6 for link in arm.links)
    return n_links, n_modes, n_state, n_u, n_s, n_free


DRIVE_CHUNK_SAMPLES = 2**18   # drive samples the integration holds at once (model.integration integrates in chunks)


def memory_bytes(arm, options, steps: float = 0.0) -> float:
    """Estimated peak memory (bytes) of a simulation with ``steps`` fixed steps: the prescribed motion
    sampled at every half step (one chunk of at most :data:`DRIVE_CHUNK_SAMPLES` at a time), the stored
    states on the output grid, the recovery of displacements and
    stresses on that grid (with its temporaries), and the finite-element eigenproblems."""
    return _memory_bytes(_sizes(arm, options), options, steps, 2.0 * DRIVE_CHUNK_SAMPLES)


def spatial_memory_bytes(arm, options, steps: float = 0.0) -> float:
    """:func:`memory_bytes` of a spatial arm, whose compiled integration samples the whole drive at once."""
    return _memory_bytes(spatial_sizes(arm, options), options, steps, math.inf)


def _memory_bytes(sizes, options, steps: float, drive_samples: float) -> float:
    n_links, n_modes, n_state, n_u, n_s, n_free = sizes
    n_t = options.n_time_points
    drive = min(2.0 * steps + 1.0, drive_samples) * n_links * (3 if options.driving == "prescribed" else 4)
    history = n_t * (2.0 * n_state + 4.0 * n_u + 12.0 * n_s + 8.0 * n_links)
    eigen = 12.0 * n_free ** 2 + 4.0 * n_modes ** 2 * n_links
    return 8.0 * (drive + history + eigen)


def seconds(steps: float, n_state: int, options) -> float:
    """Estimated wall time of ``steps`` steps (measured: ~7 us per right-hand side for 8 states in the
    compiled kernel, ~150 us through SciPy's solve_ivp)."""
    n = n_state / 2 + 2
    per_rhs = 6e-6 + 2e-8 * n ** 2 + 1e-9 * n ** 3 / 3.0
    rhs_per_step = RHS_PER_STEP.get(options.integrator)
    if rhs_per_step is None:          # SciPy: a Python call per right-hand side (measured ~150 us)
        per_rhs, rhs_per_step = per_rhs + 1.5e-4, 10
    elif options.kernel == "numpy":   # the reference kernel: the same Python cost per right-hand side
        per_rhs += 1.5e-4
    return steps * rhs_per_step * per_rhs


def assembly_seconds(arm) -> float:
    """Estimated time of the finite-element matrices (the dense quadrature of fem.consistent_mass: ~4 n_el
    points times (3 n_el)^2, measured ~13 s for one 512-element link), of each link's eigenproblem and of
    the three coupled eigenproblems of the step refinement (~1e-9 n^3 s each: ~90 s for 3072 modes)."""
    fe = sum(1.4e-9 * (4 * link.n_elements) * (3 * link.n_elements + 3) ** 2 * 2 for link in arm.links)
    eigen = sum(1e-9 * (3 * link.n_elements) ** 3 for link in arm.links)
    coupled = 3 * 1e-9 * sum(link.n_coordinates for link in arm.links) ** 3
    return fe + eigen + coupled


def spatial_assembly_seconds(arm) -> float:
    """:func:`assembly_seconds` of a spatial arm (6 DOF per node)."""
    fe = sum(1.4e-9 * (4 * link.n_elements) * (6 * link.n_elements + 6) ** 2 * 2 for link in arm.links)
    eigen = sum(1e-9 * (6 * link.n_elements) ** 3 for link in arm.links)
    coupled = 3 * 1e-9 * sum(link.n_coordinates for link in arm.links) ** 3
    return fe + eigen + coupled


@dataclass(frozen=True)
class ModelEstimates:
    """What the budget check needs of one model: its sizes, memory and assembly estimates, and the case keys
    that set its number of modes (named in the refusals)."""

    sizes: object
    memory: object
    assembly: object
    mode_keys: str


PLANAR = ModelEstimates(_sizes, memory_bytes, assembly_seconds, "links.*.bending_modes, axial_modes")
SPATIAL = ModelEstimates(spatial_sizes, spatial_memory_bytes, spatial_assembly_seconds,
                         "links.*.bending_z_modes, bending_y_modes, axial_modes, torsion_modes")


def _refuse(what: str, estimate: str, limit: str):
    raise BudgetError(f"{what} needs {estimate}, above the budget of {limit}")


def _gib(b: float) -> str:
    return f"{b / 1024 ** 3:.3g} GiB"


def checked_dynamics(arm, trajectory, options, dynamics: ArmDynamics | None = None, substeps=None, *,
                     model: ModelEstimates = PLANAR, build=None) -> ArmDynamics:
    """The arm's dynamics (``dynamics`` if given, else ``build(arm)``, default :class:`ArmDynamics`), after
    checking the estimated work and
    memory of simulating ``trajectory`` with ``options`` against :func:`budget`; raises :class:`BudgetError`.

    ``substeps(t_grid, options, dyn, trajectory)``: the integrator's fixed steps per output interval
    (:func:`om_flexarm.model.integration.fixed_substeps`); without it the steps are not counted.
    ``model``: the estimates of the model (:data:`PLANAR`; :func:`checked_spatial_dynamics` for a spatial arm).
    """
    limits = budget()
    n_t = options.n_time_points
    memory = model.memory(arm, options)
    if memory > limits["max_memory_bytes"]:
        points = (f"simulation.n_time_points = {n_t}" if options.settle_time_s <= 0.0 else
                  f"{n_t} output time points (simulation.n_time_points over the motion, and simulation.settle_time_s "
                  f"= {options.settle_time_s:.3g} s at the same spacing)")
        _refuse(f"{points} with {sum(l.n_elements for l in arm.links)} elements "
                f"(links.*.n_elements) and {model.sizes(arm, options)[1]} modal coordinates ({model.mode_keys}, basis)",
                f"about {_gib(memory)} of memory", f"{_gib(limits['max_memory_bytes'])} ({ENV_MEMORY})")
    assembly = model.assembly(arm) if dynamics is None else 0.0
    if assembly > limits["warn_seconds"]:
        _warn_long(assembly, f"the finite-element matrices and eigenproblems of "
                             f"{sum(l.n_elements for l in arm.links)} elements and {model.sizes(arm, options)[1]} modes")
    dyn = dynamics if dynamics is not None else (ArmDynamics if build is None else build)(arm)
    t_end = trajectory.duration_s + options.settle_time_s
    steps, driver = 0.0, ""
    if options.integrator in RHS_PER_STEP and substeps is not None:
        grid = np.linspace(0.0, t_end, n_t)
        sub = substeps(grid, options, dyn, trajectory)
        steps = float(sub) * (n_t - 1)
        by_step = math.ceil((t_end / (n_t - 1)) / options.max_step_s - 1e-9) * (n_t - 1)
        driver = (f"simulation.max_step_s = {options.max_step_s:.3g} s" if steps <= by_step else
                  "the stiffest coupled frequency (diameters, links.*.youngs_modulus_Pa, density_kg_m3)")
    else:     # SciPy: explicit methods are held to omega h below their stability limit; the implicit ones
        # (LSODA, BDF, Radau) are not, so for them the same count is only a guess, used for the warning
        omega = _highest(dyn, trajectory, substeps, options)
        steps = t_end * omega / SCIPY_EXPLICIT_STABILITY
        driver = f"the stiffest coupled frequency with simulation.integrator = {options.integrator!r}"
    n_state = model.sizes(arm, options)[2]
    what = (f"trajectory.duration_s + simulation.settle_time_s = {t_end:.3g} s, stepped by {driver}," if driver else
            "the simulation")
    if steps > limits["max_steps"] and options.integrator not in IMPLICIT_SCIPY:
        _refuse(what, f"{steps:.3g} integration steps", f"{limits['max_steps']:.3g} steps ({ENV_STEPS})")
    memory = model.memory(arm, options, steps if options.integrator in RHS_PER_STEP else 0.0)
    if memory > limits["max_memory_bytes"]:
        _refuse(what + f" {steps:.3g} steps,", f"about {_gib(memory)} of memory",
                f"{_gib(limits['max_memory_bytes'])} ({ENV_MEMORY})")
    wall = seconds(steps, n_state, options)
    if wall > limits["warn_seconds"]:
        _warn_long(wall, f"{steps:.2g} integration steps of {n_state} states")
    return dyn


def checked_spatial_dynamics(arm, motion, options, build, dynamics=None, substeps=None):
    """:func:`checked_dynamics` of a spatial arm (:class:`om_flexarm.model.spatial.arm.Arm`): the same limits
    and wording, the spatial model's sizes; ``build(arm)`` makes its dynamics
    (:class:`~om_flexarm.model.spatial.dynamics.SpatialDynamics`), ``substeps`` is the spatial
    :func:`~om_flexarm.model.spatial.simulate.fixed_substeps`."""
    return checked_dynamics(arm, motion, options, dynamics, substeps, model=SPATIAL, build=build)


def _warn_long(wall: float, what: str):
    warnings.warn(f"this simulation will take long: about {wall:.2g} s for {what} (an estimate; {ENV_WARN} "
                  "sets this threshold)", LongRunWarning, stacklevel=4)


def _highest(dyn, trajectory, substeps, options) -> float:
    """The stiffest coupled circular frequency, read back from the rk4 step refinement of ``substeps``."""
    if substeps is None or dyn.n_modes == 0:
        return 0.0
    probe = dataclasses.replace(options, integrator="rk4", kernel="compiled", max_step_s=1e300, n_time_points=2)
    t_end = trajectory.duration_s + options.settle_time_s
    return substeps(np.array([0.0, t_end]), probe, dyn, trajectory) * 2.5 / t_end   # 2.5: RK4_STABILITY
