"""The constraint-margin map of a spatial response: per node, worst over its section's ring, and around the ring
of the most critical nodes (where on the section the stress constraint binds).

A spatial response has the von Mises equivalent stress ``s`` at every ring point of both nodes of every element
(labels ``L<link>E<element>N<node>-<point>``, :mod:`om_flexarm.model.spatial.recovery`), constrained by
``g = 1 - s / s_allow >= 0`` (the histories of :func:`om_flexarm.constraints.histories.constraint_histories`;
their rows ``1 + s / s_allow`` are never active), and the 3-D deviation, ``g = 1 - delta / delta_max``.

* Top panel, one row per node of every link (``L1 N0`` is link 1's joint end), the smallest margin over its
  ring points and over the elements on either side of it, and a last row for the deviation; time along the
  horizontal axis.  The colour is the utilisation ``1 - g`` on a log scale from 1 % (green) to 100 % (red),
  as in the planar map (:mod:`om_flexarm.figures.margin_map`).  Markers: ``^`` the instant of each node's
  smallest margin, white circles the deviation peaks within 90 % of the largest, the filled one the
  deviation's most critical instant; the star the most critical of them all (the smallest margin), named in
  the title; a legend below the map says what each marker is.
* Bottom panels, for the most critical nodes (``n_nodes``, smallest stress margin first): the utilisation at
  every ring point (rows, by the angle from the link's +y axis towards +z) over time, the worst of the two
  elements at an inner node, with a star at the worst point; and a polar plot of the section of the most
  critical node, seen from the link's tip (y right, z up), with the utilisation around the ring at the instant
  of its worst stress (its radial labels on the ray where the polygon is narrowest, clear of it).

Titles name the points in words (:mod:`om_flexarm.figures.point_names`: "ring point at 135°, middle of link 1");
tick labels keep the compact names.

Every image carries a gid (``nodes``, ``ring-L<link>N<node>``) so tests can read back what was drawn.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import matplotlib
import numpy as np

from .margin_map import BUCKLING_ROW, buckling_handle, buckling_margin_history, buckling_row, deviation_peaks, marker_handles
from .point_names import describe_point, node_words
from .style import new_figure, save_rgb
from ..constraints.histories import constraint_histories
from ..constraints.most_critical import mcc

LABEL = re.compile(r"L(\d+)E(\d+)N(\d+)-(.+)")
FLOOR = 1e-300         # utilisation drawn for a zero stress (the log colour scale's 'under')


@dataclass(frozen=True)
class NodeRing:
    """The stress points at one node: ``columns`` (n_elements at the node, n_ring) index the stress arrays,
    ring points ordered by ``angles_deg`` (from the link's +y towards +z)."""

    link: int            # 1-based
    node: int            # 0-based within the link (0 = joint)
    elements: tuple      # the elements (1-based) whose end is this node
    points: tuple        # ring point labels, by angle
    angles_deg: np.ndarray
    columns: np.ndarray

    @property
    def name(self) -> str:
        return f"L{self.link} N{self.node}"

    def words(self, n_elements: int | None = None) -> str:
        """'middle of link 1' (``n_elements``: of the link)."""
        return node_words(self.link, self.node, n_elements)

    @property
    def gid(self) -> str:
        return f"ring-L{self.link}N{self.node}"


def ring_angles_of_case(case) -> dict:
    """{link (1-based): {point label: angle (deg) of the point (y, z) from +y towards +z}} of a spatial case."""
    out = {}
    for k, link in enumerate(case.links):
        if link.rigid:                       # no ring points
            continue
        sec = link.section_of(1.0).section()
        ang = np.degrees(np.arctan2(sec.points_z_m, sec.points_y_m)) % 360.0
        out[k + 1] = dict(zip(sec.point_labels, (float(a) for a in ang)))
    return out


def node_rings(stress_labels, ring_angles: dict) -> list[NodeRing]:
    """The nodes of a spatial response's stress labels (see :class:`NodeRing`), links from the base, nodes from
    the joint; a ``ValueError`` for a label not of the form ``L<link>E<element>N<node>-<point>``."""
    groups: dict = {}
    for j, label in enumerate(stress_labels):
        m = LABEL.fullmatch(label)
        if m is None:
            raise ValueError(f"stress label {label!r}: expected L<link>E<element>N<node>-<point>")
        link, element, node, point = int(m[1]), int(m[2]), int(m[3]), m[4]
        groups.setdefault((link, node), {}).setdefault(element, {})[point] = j
    rings = []
    for (link, node), by_element in sorted(groups.items()):
        angles = ring_angles[link]
        points = tuple(sorted(next(iter(by_element.values())), key=lambda p: angles[p]))
        elements = tuple(sorted(by_element))
        columns = np.array([[by_element[e][p] for p in points] for e in elements], dtype=int)
        rings.append(NodeRing(link, node, elements, points, np.array([angles[p] for p in points]), columns))
    return rings


def node_margins(g_stress, rings) -> np.ndarray:
    """Smallest margin of every node over its ring and elements, (n_nodes, n_t), from g (n_s, n_t)."""
    return np.array([g_stress[r.columns.ravel()].min(axis=0) for r in rings])


def ring_margins(g_stress, ring: NodeRing) -> np.ndarray:
    """Margin at every ring point of one node, the smaller of its elements', (n_ring, n_t)."""
    return g_stress[ring.columns].min(axis=0)


def _cmap():
    base = matplotlib.colormaps["RdYlGn_r"]
    return base.with_extremes(over="magenta", under=base(0.0))


def _tick(point: str, angle: float) -> str:
    """'45 deg' for a ring point named by its angle (a045), else 'top, 0 deg'."""
    return f"{angle:.4g}°" if re.fullmatch(r"a[0-9.]+", point) else f"{point}, {angle:.4g}°"


def ring_margin_map_figure(t_s, equivalent_stress_Pa, deviation_m, stress_labels, ring_angles: dict,
                           allowable_stress_Pa, max_deviation_m, title: str = "", n_nodes: int = 2,
                           buckling_margin=None):
    """The map (see the module docstring) as a matplotlib Figure; ``buckling_margin`` (n_t,): a row below the
    deviation, the smallest local buckling margin over the ring points at every instant
    (:func:`~om_flexarm.figures.margin_map.buckling_margin_history`), none if None."""
    from matplotlib.colors import LogNorm
    from matplotlib.ticker import MaxNLocator
    t = np.asarray(t_s, dtype=float)
    g = constraint_histories(equivalent_stress_Pa, deviation_m, allowable_stress_Pa, max_deviation_m)
    n_s = len(stress_labels)
    g_stress, g_dev = g[:n_s], g[-1]
    rings = node_rings(stress_labels, ring_angles)
    nodes = node_margins(g_stress, rings)
    value, index = mcc(g)
    n_rows = len(rings)
    norm = LogNorm(vmin=0.01, vmax=1.0)
    cmap = _cmap()
    dt = t[1] - t[0] if len(t) > 1 else 1.0
    pad = 0.015 * (t[-1] - t[0]) if len(t) > 1 else 0.5
    xlim = (t[0] - dt / 2 - pad, t[-1] + dt / 2 + pad)
    extent_t = (t[0] - dt / 2, t[-1] + dt / 2)

    critical = list(np.argsort(nodes.min(axis=1), kind="stable")[:max(1, min(n_nodes, n_rows))])
    n_ring = max(len(rings[c].points) for c in critical)
    extra = [] if buckling_margin is None else [np.asarray(buckling_margin, dtype=float)]
    n_top = n_rows + 1 + len(extra)
    fig = new_figure((11.0, 0.26 * n_top + 0.22 * n_ring + 4.4), layout="constrained")
    outer = fig.add_gridspec(2, 1, height_ratios=[0.26 * n_top + 1.0, 0.22 * n_ring + 1.6])
    ax = fig.add_subplot(outer[0])
    util = np.maximum(1.0 - np.vstack([nodes, g_dev[None], *[e[None] for e in extra]]), FLOOR)
    im = ax.imshow(util, aspect="auto", cmap=cmap, norm=norm, interpolation="nearest",
                   extent=(*extent_t, n_top - 0.5, -0.5))
    im.set_gid("nodes")
    ax.set_xlim(*xlim)
    node_worst = np.argmin(nodes, axis=1)
    ax.plot(t[node_worst], np.arange(n_rows), "^", ms=5.5, mfc="white", mec="k", mew=0.9, zorder=4)
    peaks = deviation_peaks(deviation_m)
    ax.plot(t[peaks], np.full(len(peaks), n_rows), "o", ms=8, mfc="white", mec="k", mew=1.2, zorder=4)
    ax.plot(t[index[-1]], n_rows, "o", ms=8, mfc="k", mec="white", mew=1.2, zorder=5)
    j = int(np.argmin(value))
    if j == g.shape[0] - 1:
        star_row, active = n_rows, "deviation"
    else:
        col = j % n_s
        star_row = next(r for r, ring in enumerate(rings) if col in ring.columns)
        active = f"stress, {describe_point(stress_labels[col], stress_labels)}"
    for colour, width in (("yellow", 1.6), ("k", 0.6)):
        ax.plot(t[index[j]], star_row, "*", ms=18, mfc="none", mec=colour, mew=width, zorder=6)
    if extra:
        buckling_row(ax, t, n_rows + 1, extra[0])
    ax.set_yticks(np.arange(n_top))
    ax.set_yticklabels([r.name for r in rings] + ["deviation"] + [BUCKLING_ROW] * len(extra), fontsize=8)
    ax.set_ylabel("node (link, node from its joint),\nworst over the ring", fontsize=8)
    ax.set_xlabel("time (s)", fontsize=8)
    ax.tick_params(labelsize=8)
    s_worst = int(np.argmin(g_stress.min(axis=1)))
    heading = f"{title}\n" if title else ""
    ax.set_title(f"{heading}utilisation 1 - g over time; most critical: {active}, g = {value[j]:+.4f} at t = "
                 f"{t[index[j]]:.4f} s;\nlargest von Mises stress at {describe_point(stress_labels[s_worst], stress_labels)}, g = "
                 f"{g_stress[s_worst].min():+.4f}", fontsize=9, wrap=True)
    bar = fig.colorbar(im, ax=ax, extend="both", pad=0.01)
    bar.set_label("utilisation 1 - g:\nvon Mises/allowable or\ndeviation/allowable\n(magenta: over the limit)",
                  fontsize=8)
    bar.ax.tick_params(labelsize=8)
    fig.legend(handles=marker_handles(stress=(("^", "node (worst over its ring)"),))
               + [matplotlib.lines.Line2D([], [], ls="", marker="*", ms=12, mfc="none", mec="k",
                                          label="worst ring point and instant (lower panels)")]
               + ([buckling_handle()] if extra else []),
               loc="outside lower center", ncol=3, fontsize=8, frameon=False)
    per_link = {}
    for r in rings:
        per_link[r.link] = max(per_link.get(r.link, 0), r.node)

    bottom = outer[1].subgridspec(1, len(critical) + 1, width_ratios=[1.0] * len(critical) + [0.55])
    for p, c in enumerate(critical):
        ring = rings[c]
        m = ring_margins(g_stress, ring)
        axr = fig.add_subplot(bottom[0, p])
        imr = axr.imshow(np.maximum(1.0 - m, FLOOR), aspect="auto", cmap=cmap, norm=norm, interpolation="nearest",
                         extent=(*extent_t, len(ring.points) - 0.5, -0.5))
        imr.set_gid(ring.gid)
        axr.set_xlim(*xlim)
        i, n = np.unravel_index(int(np.argmin(m)), m.shape)
        for colour, width in (("yellow", 1.6), ("k", 0.6)):
            axr.plot(t[n], i, "*", ms=14, mfc="none", mec=colour, mew=width, zorder=6)
        axr.set_yticks(np.arange(len(ring.points)))
        axr.set_yticklabels([_tick(pt, a) for pt, a in zip(ring.points, ring.angles_deg)], fontsize=8)
        axr.tick_params(labelsize=8)
        axr.set_xlabel("time (s)", fontsize=8)
        if p == 0:
            axr.set_ylabel("ring point: angle from\nlink +y towards +z", fontsize=8)
        sides = (f", worse of elements {ring.elements[0]} and {ring.elements[1]}" if len(ring.elements) > 1 else
                 f", element {ring.elements[0]}")
        axr.set_title(f"{'most critical' if p == 0 else 'next'} node: {ring.words(per_link[ring.link])}{sides}:\n"
                      f"worst g = {m[i, n]:+.4f} at {_tick(ring.points[i], ring.angles_deg[i])}, t = {t[n]:.4f} s",
                      fontsize=8)
    # the section of the most critical node at its worst instant, seen from the link's tip
    ring = rings[critical[0]]
    m = ring_margins(g_stress, ring)
    n = int(np.argmin(m.min(axis=0)))
    axp = fig.add_subplot(bottom[0, -1], projection="polar")
    ang = np.radians(np.append(ring.angles_deg, ring.angles_deg[0]))
    u = 1.0 - np.append(m[:, n], m[0, n])
    axp.plot(ang, u * 100.0, color="C3", lw=1.4, marker="o", ms=3.5, zorder=3)
    axp.fill(ang, u * 100.0, color="C3", alpha=0.15)
    i = int(np.argmin(m[:, n]))
    axp.plot(ang[i], u[i] * 100.0, "*", ms=13, mfc="yellow", mec="k", mew=0.6, zorder=4)
    top = max(float(u.max()) * 100.0 * 1.15, 1e-9)
    axp.set_ylim(0.0, top)
    axp.set_xticks(np.radians([0, 90, 180, 270]))
    axp.set_xticklabels(["+y", "+z", "-y", "-z"], fontsize=9)
    # radial labels on the ray where the polygon is narrowest, only those outside it
    ray, inner = _narrowest_ray(ang[:-1], u[:-1] * 100.0)
    ticks = [v for v in MaxNLocator(4).tick_values(0.0, top) if 1.1 * inner < v < top]
    axp.set_yticks(ticks if ticks else [top / 1.15])
    axp.set_rlabel_position(np.degrees(ray))
    axp.tick_params(axis="y", labelsize=8)
    axp.set_title(f"{ring.words(per_link[ring.link])} at t = {t[n]:.4f} s:\nutilisation (%) around the section,\n"
                  "seen from the tip", fontsize=8)
    return fig


def _narrowest_ray(angles_rad, radius):
    """(angle, radius) of the ray (1 deg steps) on which the closed polygon of vertices (angle, radius), drawn
    with straight edges, comes nearest to the centre."""
    pts = np.column_stack([radius * np.cos(angles_rad), radius * np.sin(angles_rad)])
    a, b = pts, np.roll(pts, -1, axis=0)
    best = (0.0, np.inf)
    for phi in np.radians(np.arange(0.0, 360.0, 1.0)):
        d = np.array([np.cos(phi), np.sin(phi)])
        e = b - a
        den = d[0] * e[:, 1] - d[1] * e[:, 0]
        ok = np.abs(den) > 1e-15
        r = np.where(ok, (a[:, 0] * e[:, 1] - a[:, 1] * e[:, 0]) / np.where(ok, den, 1.0), np.inf)
        s = np.where(ok, (a[:, 0] * d[1] - a[:, 1] * d[0]) / np.where(ok, den, 1.0), -1.0)
        hit = r[(r >= 0) & (s >= -1e-12) & (s <= 1 + 1e-12)]
        if hit.size and hit.max() < best[1]:
            best = (float(phi), float(hit.max()))
    return best if np.isfinite(best[1]) else (0.0, float(np.max(radius)))


def ring_margin_map(t_s, equivalent_stress_Pa, deviation_m, stress_labels, ring_angles: dict, allowable_stress_Pa,
                    max_deviation_m, out_path, title: str = "", n_nodes: int = 2, dpi: int = 110,
                    buckling_margin=None) -> Path:
    """PNG of the map (see the module docstring)."""
    return save_rgb(ring_margin_map_figure(t_s, equivalent_stress_Pa, deviation_m, stress_labels, ring_angles,
                                           allowable_stress_Pa, max_deviation_m, title, n_nodes, buckling_margin),
                    out_path, dpi)


def ring_margin_map_of_response(case, response, out_path, title: str = "", n_nodes: int = 2, design_m=None) -> Path:
    """The map of a spatial ``response`` of ``case`` (its von Mises stresses, the case's allowables) at the design
    ``design_m`` (m; the initial one if None: the buckling row's critical stresses)."""
    c = case.constraints
    return ring_margin_map(response.t_s, response.equivalent_stress_Pa, response.deviation_m, response.stress_labels,
                           ring_angles_of_case(case), c.allowable_stress_Pa, c.max_deviation_m, out_path, title,
                           n_nodes, buckling_margin=buckling_margin_history(case, response, design_m))
