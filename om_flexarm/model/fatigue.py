"""Fatigue over the duty cycle: rainflow counting, a mean-stress correction and Miner's rule.

For every stress point, the normal-stress history of one duty cycle (every task of the case, in order, one
after the other) is cut into cycles by rainflow counting (ASTM E1049-85 (2017), section 5.4.4, by the PyPI
library ``rainflow``, which implements it; its ``extract_cycles`` returns each cycle's two turning points as
indices into the history).  The history is repeated in service, so it is first rotated to start at its largest
absolute value: the residue of a single pass then closes into full cycles as it would in the repeated history.

A cycle of range ``2 sigma_a`` about the mean ``sigma_m`` is made fully reversed by Goodman's line
``sigma_ar = sigma_a / (1 - sigma_m / sigma_u)`` for a tensile mean (J. Goodman, Mechanics Applied to
Engineering, 1899; N. E. Dowling, Mechanical Behavior of Materials, 4th ed., 2013, section 9.7); a compressive
mean is given no credit (``sigma_ar = sigma_a``, conservative).  The material's Basquin line
``sigma_ar = sigma_f' (2 N_f)^b`` (:mod:`om_flexarm.model.materials`) gives the cycles to failure, and
Miner's rule (M. A. Miner, Cumulative damage in fatigue, J. Appl. Mech. 12, 1945) the damage of one duty
cycle ``D = sum n_i / N_f,i`` (``n_i`` 1 or 1/2); the life is ``1 / (D x cycles per hour)`` hours.

The damage is a smooth function of the stress samples once the cycles (their turning-point indices) are fixed:
:func:`cycle_damage` takes the indices of :func:`rainflow_cycles` and returns the damage and its gradient with
respect to every sample, the derivative an optimiser needs (frozen cycle extraction); it equals the
finite-difference derivative wherever a small change of the samples leaves the cycle set unchanged.
The spatial model's torsional shear stress is not included (the normal stress of axial force and biaxial
bending is counted).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import rainflow

from .materials import material


@dataclass(frozen=True)
class Cycles:
    """Rainflow cycles of a history: turning-point indices ``start``, ``end`` and counts (1 or 0.5)."""

    start: np.ndarray
    end: np.ndarray
    count: np.ndarray

    def ranges(self, history) -> np.ndarray:
        s = np.asarray(history, dtype=float)
        return np.abs(s[self.start] - s[self.end])

    def means(self, history) -> np.ndarray:
        s = np.asarray(history, dtype=float)
        return 0.5 * (s[self.start] + s[self.end])


def rainflow_cycles(history, repeated: bool = False) -> Cycles:
    """Rainflow cycles of a 1-D history (ASTM E1049, by ``rainflow.extract_cycles``); ``repeated``: the history
    repeats in service, so it is rotated to start at its largest absolute value first (indices stay those of
    the original samples)."""
    s = np.asarray(history, dtype=float).ravel()
    order = np.arange(s.size)
    if repeated and s.size > 2:
        k = int(np.argmax(np.abs(s)))
        order = np.concatenate([order[k:], order[:k + 1]])     # close the loop at the peak
    found = [(i, j, n) for _, _, n, i, j in rainflow.extract_cycles(s[order])]
    if not found:
        return Cycles(np.zeros(0, dtype=int), np.zeros(0, dtype=int), np.zeros(0))
    i, j, n = (np.asarray(v) for v in zip(*found))
    return Cycles(order[i.astype(int)], order[j.astype(int)], n.astype(float))


def cycle_damage(history, cycles: Cycles, material, gradient: bool = False):
    """Miner's damage of ``cycles`` (fixed turning points) on ``history`` (Pa), with Goodman's correction and
    the material's Basquin line; with ``gradient``, also d damage / d history (same shape)."""
    s = np.asarray(history, dtype=float).ravel()
    si, sj = s[cycles.start], s[cycles.end]
    amp = 0.5 * np.abs(si - sj)
    mean = 0.5 * (si + sj)
    su = material.ultimate_strength_Pa
    tensile = mean > 0
    factor = np.where(tensile, 1.0 / (1.0 - mean / su), 1.0)
    sar = amp * factor
    m = -1.0 / material.sn_exponent
    per_cycle = 2.0 * (sar / material.sn_coefficient_Pa) ** m          # 1 / N_f
    damage = float(np.sum(cycles.count * per_cycle))
    if not gradient:
        return damage
    d_sar = m * per_cycle / np.where(sar > 0, sar, 1.0) * cycles.count  # d damage / d sigma_ar
    sign = np.sign(si - sj)
    d_amp_i, d_amp_j = 0.5 * sign, -0.5 * sign
    d_fac = np.where(tensile, factor**2 / su, 0.0) * 0.5                 # d factor / d s_i (= d s_j)
    grad = np.zeros_like(s)
    np.add.at(grad, cycles.start, d_sar * (d_amp_i * factor + amp * d_fac))
    np.add.at(grad, cycles.end, d_sar * (d_amp_j * factor + amp * d_fac))
    return damage, grad


def duty_histories(task_stresses) -> np.ndarray:
    """One duty cycle's normal-stress histories: every task's (n_t, n_s) array in order, end to end."""
    return np.concatenate([np.asarray(s, dtype=float) for s in task_stresses], axis=0)


def fatigue_check(case, task_stresses) -> dict:
    """Fatigue life (h) of every stress point of the links with a material over one duty cycle of ``case``
    (``task_stresses``: one (n_t, n_s) normal-stress array per task, in task order); the shortest and where.
    Points of links without a material are not evaluated (their life is None)."""
    history = duty_histories(task_stresses)
    labels = case.stress_labels
    link_of = np.asarray([int(label[1:label.index("E")]) - 1 for label in labels])
    per_hour = case.cycles_per_hour
    lives = np.full(len(labels), np.inf)
    evaluated = np.zeros(len(labels), dtype=bool)
    for p in range(len(labels)):
        name = case.links[link_of[p]].material
        if not name:
            continue
        evaluated[p] = True
        d = cycle_damage(history[:, p], rainflow_cycles(history[:, p], repeated=True), material(name))
        lives[p] = np.inf if d <= 0 else 1.0 / (d * per_hour)
    if not evaluated.any():
        return {"fatigue_life_h": None, "fatigue_critical_point": "",
                "fatigue_note": "not evaluated: no link names a material (links.K.material)"}
    p = int(np.argmin(np.where(evaluated, lives, np.inf)))
    out = {"fatigue_life_h": float(lives[p]) if np.isfinite(lives[p]) else None,
           "fatigue_critical_point": labels[p], "fatigue_cycles_per_hour": float(per_hour)}
    skipped = sorted({k + 1 for k, l in enumerate(case.links) if not l.material and not getattr(l, 'rigid', False)})
    if skipped:
        out["fatigue_note"] = "links without a material not evaluated: " + ", ".join(map(str, skipped))
    required = float(case.constraints.fatigue_life_h)
    if required > 0:
        out["fatigue_margin"] = (float(1.0 - required / lives[p]) if np.isfinite(lives[p]) else 1.0)
    return out
