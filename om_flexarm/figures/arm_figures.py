"""The arm's own figures of one design: filmstrip, animation and constraint-margin map, as files.

:func:`arm_figures` writes ``{prefix}filmstrip.png`` (:mod:`om_flexarm.figures.filmstrip`),
``{prefix}margin_map.png`` (:mod:`om_flexarm.figures.margin_map`) and, with ``gif=True``,
``{prefix}animation.gif`` for a case and a design; for a spatial case the 3-D filmstrip and animation
(:mod:`om_flexarm.figures.filmstrip3d`) and the margin map over the ring points
(:mod:`om_flexarm.figures.ring_margin_map`) under the same names; :func:`arm_figures_of_recording` does it for the final
design of a recording file (re-simulated: the recorder keeps stresses and deviation, not the modal
coordinates), or for its last recorded design when the run was interrupted.  These are what
``om-flexarm plot`` (per recording file) and ``om-flexarm animate`` (per case) write.

A design whose deformation leaves the model's small-deformation range is refused as ``simulate`` refuses it
(:class:`~om_flexarm.model.recovery.ValidityError`, one line), before any figure is drawn: its motion is not
a result, and a drawing of it would look like one.
"""
from __future__ import annotations

from pathlib import Path

from ..model.recovery import ValidityError
from .filmstrip import animation_gif, filmstrip
from .filmstrip3d import animation_gif_3d, filmstrip_3d
from .margin_map import margin_map_of_response
from .recordings import recorded_design
from .ring_margin_map import ring_margin_map_of_response

# the figures of each model kind (om_flexarm.case.kind), by its name: filmstrip, animation, margin map
FIGURES = {"planar": (filmstrip, animation_gif, margin_map_of_response),
           "spatial": (filmstrip_3d, animation_gif_3d, ring_margin_map_of_response)}


def arm_figures(case, diameters_m=None, out_dir=".", prefix: str = "", gif: bool = False,
                scale: float | None = None, title: str = "", response=None) -> list[Path]:
    """Filmstrip, margin map (and GIF) of ``case`` at ``diameters_m`` (m; the initial design if None), or
    :class:`~om_flexarm.model.recovery.ValidityError` when the response leaves the small-deformation range."""
    out_dir = Path(out_dir)
    strip, gif_of, margin_map_of = FIGURES[case.kind.name]
    dyn = case.kind.model(case.arm(diameters_m))
    response = (response if response is not None else case.simulate(diameters_m)).check_validity()
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [strip(dyn, response, out_dir / f"{prefix}filmstrip.png", scale=scale, title=title),
             margin_map_of(case, response, out_dir / f"{prefix}margin_map.png", title=title, design_m=diameters_m)]
    if gif:
        files.append(gif_of(dyn, response, out_dir / f"{prefix}animation.gif", scale=scale, title=title))
    return files


def recorded_arm_designs(path, label: str | None = None) -> list[tuple]:
    """What :func:`arm_figures_of_recording` draws of a recording, simulated and checked before anything is drawn:
    one ``(task case, design, prefix, title, response)`` per task of the recorded design; a design outside the
    small-deformation range is refused (:class:`~om_flexarm.model.recovery.ValidityError`, naming the file and the
    task)."""
    case, d, what = recorded_design(path)
    out = []
    for k, task in enumerate(case.task_list):     # a multi-task design: the figures of every task
        name = f"{Path(path).stem}_{task.name}_" if case.is_multi_task else f"{Path(path).stem}_"
        title = (f"{label or Path(path).stem}{', task ' + task.name if case.is_multi_task else ''}, {what}, D = "
                 + ", ".join(f"{x * 1e3:.2f}" for x in d) + " mm")
        one = case.for_task(k)
        try:
            response = one.simulate(d).check_validity()
        except ValidityError as exc:
            raise ValidityError(f"{path}: {what}{', task ' + task.name if case.is_multi_task else ''}: {exc}") \
                from None
        out.append((one, d, name, title, response))
    return out


def arm_figures_of_recording(path, out_dir=".", gif: bool = False, scale: float | None = None,
                             label: str | None = None, designs: list | None = None) -> list[Path]:
    """:func:`arm_figures` of the recorded design, files prefixed with the recording's stem; a recorded design
    outside the small-deformation range is refused (:class:`~om_flexarm.model.recovery.ValidityError`, naming
    the file and the task) before any file is written; ``designs``: :func:`recorded_arm_designs` of ``path``,
    when the caller has checked them already."""
    designs = recorded_arm_designs(path, label) if designs is None else designs
    files = []
    for task, d, prefix, title, response in designs:
        files += arm_figures(task, d, out_dir, prefix=prefix, gif=gif, scale=scale, title=title, response=response)
    return files
