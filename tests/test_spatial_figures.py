"""The figures of a spatial arm (issue 12): the 3-D filmstrip and animation, the margin map over the ring points,
and `om-flexarm animate` / `plot` for spatial cases and recordings.

What is drawn is read back from the figures (line and image data) and compared with the design chain's own
recovery from nodal displacements (:class:`om_flexarm.model.spatial.nodal.NodalRecovery`), a code path apart
from the modal shapes and frames the figures draw with."""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import om_flexarm as fa
from om_flexarm.cli import main
from om_flexarm.figures.arm_figures import arm_figures
from om_flexarm.figures.filmstrip3d import animation_gif_3d, filmstrip_3d_figure
from om_flexarm.figures.ring_margin_map import _tick, node_rings, ring_angles_of_case, ring_margin_map_figure
from om_flexarm.model.spatial.dynamics import SpatialDynamics

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ("scara_pick", "articulated_3dof")
# the basis is not what these tests check (tests/test_basis.py does): the clamped-free one keeps them at their
# size on rk4
FAST = ["simulation.n_time_points=41", "simulation.max_step_s=5e-4", 'links.*.basis="clamped-free"']


@pytest.fixture(scope="module", params=EXAMPLES)
def run(request):
    case = fa.load_case(ROOT / "cases" / f"{request.param}.toml", FAST)
    r = case.simulate()
    U = np.concatenate([d.reshape(len(r.t_s), -1) for d in r.nodal_displacements], axis=1)
    return case, SpatialDynamics(case.arm()), r, U


def _lines(fig, prefix):
    """{(time index, link): (n, 3) points} of the 3-D lines whose gid starts with ``prefix``."""
    out = {}
    for ax in fig.axes:
        if ax.name != "3d":
            continue
        for line in ax.get_lines():
            gid = line.get_gid() or ""
            if gid.startswith(prefix + "-"):
                n, k = map(int, gid.split("-")[1:])
                out[(n, k)] = np.column_stack(line.get_data_3d())
    return out


def test_filmstrip_draws_the_recovered_arm_at_the_stated_magnification(run):
    case, dyn, r, U = run
    fig = filmstrip_3d_figure(dyn, r, n_snapshots=4, title=case.name)
    scale = float(re.search(r"deformation magnified x([0-9.e+]+);", fig._suptitle.get_text())[1])
    # the automatic magnification shows the largest deflection (at least the largest deviation) as <= 15 % of
    # the reach, and is a round number
    reach = sum(link.length_m for link in case.links)
    assert scale * r.max_deviation_m <= 0.15 * reach
    assert scale / 10 ** np.floor(np.log10(scale)) in (1.0, 2.0, 5.0)
    deformed, rigid = _lines(fig, "deformed"), _lines(fig, "rigid")
    shown = sorted({n for n, _ in deformed})
    assert int(np.argmax(r.deviation_m)) in shown and len(shown) >= 4
    last = len(case.links) - 1
    rec = case.nodal_recovery()
    for n in shown:
        # the magnified arm's tip: the nodal recovery's end effector with every nodal displacement x scale
        np.testing.assert_allclose(deformed[n, last][-1], rec.end_effector(r.theta_rad[n:n + 1], scale * U[n:n + 1])[0],
                                   atol=1e-12)
        np.testing.assert_allclose(rigid[n, last][-1], r.rigid_end_effector_m[n], atol=1e-12)
        np.testing.assert_allclose(deformed[n, 0][0], case.model.base_position_m, atol=1e-15)   # clamped at the base
        for k in range(1, last + 1):       # each link starts where the one before it ends
            np.testing.assert_allclose(deformed[n, k][0], deformed[n, k - 1][-1], atol=1e-12)
    # equal scales: every 3-D box has the proportions of its axis limits
    for ax in (a for a in fig.axes if a.name == "3d"):
        spans = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())])
        np.testing.assert_allclose(ax.get_box_aspect() / np.max(ax.get_box_aspect()), spans / spans.max(), rtol=1e-9)


def test_filmstrip_at_scale_one_ends_at_the_recovered_end_effector(run):
    case, dyn, r, _ = run
    fig = filmstrip_3d_figure(dyn, r, scale=1.0, n_snapshots=3)
    assert "deformation magnified x1;" in fig._suptitle.get_text()
    for (n, k), points in _lines(fig, "deformed").items():
        if k == len(case.links) - 1:
            np.testing.assert_allclose(points[-1], r.end_effector_m[n], atol=1e-12)


def test_ring_margin_map_shows_the_worst_stress_where_it_is(run):
    case, _, r, U = run
    c = case.constraints
    fig = ring_margin_map_figure(r.t_s, r.equivalent_stress_Pa, r.deviation_m, r.stress_labels,
                                 ring_angles_of_case(case), c.allowable_stress_Pa, c.max_deviation_m)
    images = {im.get_gid(): np.asarray(im.get_array()) for ax in fig.axes for im in ax.get_images()}
    # independent: the von Mises stresses of the nodal recovery
    s = case.nodal_recovery().stresses(U, case.initial_diameters_m)[2]
    worst_point = int(np.argmax(np.max(s, axis=0)))
    worst_g = 1.0 - float(np.max(s)) / c.allowable_stress_Pa
    nodes = images["nodes"]
    n_nodes = sum(link.n_elements + 1 for link in case.links)
    assert nodes.shape == (n_nodes + 1, len(r.t_s))
    assert 1.0 - nodes[:-1].max() == pytest.approx(worst_g, abs=1e-9)
    np.testing.assert_allclose(nodes[-1], r.deviation_m / c.max_deviation_m, rtol=1e-12)
    # the most critical node's ring panel: its worst margin is the worst stress margin of the whole arm,
    # at the ring point and the instant where the nodal recovery has it
    m = re.fullmatch(r"L(\d+)E(\d+)N(\d+)-(.+)", r.stress_labels[worst_point])
    ring_gid = f"ring-L{m[1]}N{m[3]}"
    ring = images[ring_gid]
    assert ring.shape == (8, len(r.t_s))
    assert 1.0 - ring.max() == pytest.approx(worst_g, abs=1e-9)
    panel = next(ax for ax in fig.axes for im in ax.get_images() if im.get_gid() == ring_gid)
    angle = ring_angles_of_case(case)[int(m[1])][m[4]]
    assert f"at {_tick(m[4], angle)}, t = {r.t_s[int(np.argmax(s[:, worst_point]))]:.4f} s" in panel.get_title()
    # rows ordered by the ring angle from +y towards +z
    labels = [t.get_text() for t in panel.get_yticklabels()]
    assert labels[0].startswith("top") and labels[4].startswith("bottom") and labels[2] == "90°"


def test_node_rings_group_both_elements_at_an_inner_node():
    case = fa.load_case(ROOT / "cases" / "articulated_3dof.toml", FAST)
    rings = node_rings(case.stress_labels, ring_angles_of_case(case))
    assert [r.name for r in rings[:3]] == ["L1 N0", "L1 N1", "L1 N2"]
    assert [r.elements for r in rings[:3]] == [(1,), (1, 2), (2,)]
    labels = np.array(case.stress_labels)
    assert list(labels[rings[1].columns[:, 2]]) == ["L1E1N1-a090", "L1E2N1-a090"]
    np.testing.assert_allclose(rings[1].angles_deg, np.arange(8) * 45.0, atol=1e-12)
    with pytest.raises(ValueError, match="stress label 'L1-top'"):
        node_rings(["L1-top"], {})
    # a rectangle twice as wide (z) as high (y): its corners at atan2(width, height) from +y
    rect = fa.load_case(ROOT / "cases" / "scara_pick.toml", ['links.*.section="rectangular"', "links.*.aspect_ratio=2"])
    ring = node_rings(rect.stress_labels, ring_angles_of_case(rect))[0]
    assert ring.points[:3] == ("top", "top+z", "+z") and ring.points[4] == "bottom"
    np.testing.assert_allclose(ring.angles_deg[:3], [0.0, np.degrees(np.arctan(2.0)), 90.0], atol=1e-12)
    assert _tick("a022.5", 22.5) == "22.5°" and _tick("top+z", 63.43494882) == "top+z, 63.43°"


def test_gif_has_the_frames(run, tmp_path):
    _, dyn, r, _ = run
    path = animation_gif_3d(dyn, r, tmp_path / "arm.gif", frames=4)
    with Image.open(path) as im:
        assert im.n_frames == 4 and im.size[0] > 600


def test_arm_figures_of_a_spatial_case(run, tmp_path):
    case, _, r, _ = run
    files = arm_figures(case, None, tmp_path, gif=False, title=case.name, response=r)
    assert [p.name for p in files] == ["filmstrip.png", "margin_map.png"]
    for p in files:
        with Image.open(p) as im:
            assert im.size[0] > 1000 and im.size[1] > 700
        assert p.stat().st_size > 50_000


def test_animate_and_plot_a_spatial_case(tmp_path, capsys):
    case_file = str(ROOT / "cases" / "scara_pick.toml")
    fast = [a for o in FAST for a in ("--set", o)]
    assert main(["animate", case_file, *fast, "--out-dir", str(tmp_path / "a"), "--scale", "100"]) == 0
    written = capsys.readouterr().out.split()
    assert [Path(p).name for p in written] == ["filmstrip.png", "margin_map.png"]
    case = fa.load_case(case_file, FAST)
    path = tmp_path / "scara.sql"
    prob = fa.build_problem(case, "ks", rho=50.0, recorder=path, maxiter=1)
    prob.run_driver()
    prob.cleanup()
    assert main(["plot", str(path), "--out-dir", str(tmp_path / "p")]) == 0
    names = sorted(Path(p).name for p in capsys.readouterr().out.split())
    assert {"scara_filmstrip.png", "scara_margin_map.png", "fig2_design_history.png", "fig4_deviation.png"} <= set(names)
    assert any(re.fullmatch(r"fig3_stress_L\dE\dN\d-\w+\.png", n) for n in names)


# issue 20, items 12-13: legibility, read back from the drawn figures
INTERNAL_LABEL = r"L\d+E\d+N\d+|L\d+ N\d+|\ba\d{3}\b"


def _bboxes(fig, artists):
    renderer = fig.canvas.get_renderer()
    return [a.get_window_extent(renderer) for a in artists if a.get_visible() and a.get_text()]


def test_filmstrip_3d_is_legible(run):
    """Fonts of at least 8 pt; the z-axis name clear of its tick labels and inside the figure; the gravity arrow
    off the tick labels and the drawn arm in the 3-D panels, outside the axes in the 2-D views."""
    case, dyn, r, _ = run
    fig = filmstrip_3d_figure(dyn, r, n_snapshots=4, title=case.name)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    panels3d = [ax for ax in fig.axes if ax.name == "3d"]
    panels2d = [ax for ax in fig.axes if ax.get_title().startswith("every snapshot")]
    assert len(panels3d) == 4 and len(panels2d) == 3
    for ax in panels3d + panels2d:
        axes = (ax.xaxis, ax.yaxis, ax.zaxis) if ax.name == "3d" else (ax.xaxis, ax.yaxis)
        for axis in axes:
            assert axis.label.get_fontsize() >= 8
            assert all(t.get_fontsize() >= 8 for t in axis.get_ticklabels())
        assert all(t.get_fontsize() >= 8 for t in ax.texts)        # the base frame's letters, 'g'
    frame_letters = [t for ax in panels3d for t in ax.texts if (t.get_gid() or "").startswith("frame-")]
    assert len(frame_letters) == 3 * len(panels3d)
    for ax in panels3d:
        z_ticks = _bboxes(fig, ax.zaxis.get_ticklabels())
        z_name = ax.zaxis.label.get_window_extent(renderer)
        assert z_ticks and not any(z_name.overlaps(b) for b in z_ticks)
        assert 0 <= z_name.x0 and z_name.x1 <= fig.bbox.x1 and 0 <= z_name.y0 and z_name.y1 <= fig.bbox.y1
        gravity = [a for a in ax.texts if a.get_gid() == "gravity"]
        assert len(gravity) == 1
        g_box = gravity[0].get_window_extent(renderer)
        ticks = [b for axis in (ax.xaxis, ax.yaxis, ax.zaxis) for b in _bboxes(fig, axis.get_ticklabels())]
        assert not any(g_box.overlaps(b) for b in ticks)
        for line in ax.get_lines():           # after the draw, a 3-D line's data are its projection
            if (line.get_gid() or "").startswith(("deformed", "rigid")):
                xy = ax.transData.transform(line.get_xydata())
                inside = ((xy[:, 0] > g_box.x0) & (xy[:, 0] < g_box.x1) & (xy[:, 1] > g_box.y0) & (xy[:, 1] < g_box.y1))
                assert not inside.any(), line.get_gid()
    for ax in panels2d:
        for g in (a for a in ax.texts if a.get_gid() == "gravity"):
            assert g.get_window_extent(renderer).x0 >= ax.get_window_extent(renderer).x1     # right of the axes


def test_flat_views_are_stretched_and_say_so(run):
    """The SCARA's sag (a few cm of z against half a metre of x and y) is stretched in the front and side views,
    by the factor the title states; the articulated arm's views are to scale."""
    from om_flexarm.figures.filmstrip3d import vertical_stretch
    case, dyn, r, _ = run
    assert vertical_stretch(0.5, 0.045) == 5.0 and vertical_stretch(0.85, 0.55) == 1.0
    fig = filmstrip_3d_figure(dyn, r, n_snapshots=4)
    views = {ax.get_title().split(",")[1].strip(): ax for ax in fig.axes
             if ax.name != "3d" and ax.get_title().startswith("every snapshot")}
    assert set(views) == {"from above (x-y)", "from the front (x-z)", "from the side (y-z)"}
    for name, ax in views.items():
        aspect = 1.0 if ax.get_aspect() == "equal" else float(ax.get_aspect())
        # the drawn arm's vertical extent, as shown, against its horizontal one
        xy = np.vstack([line.get_xydata() for line in ax.get_lines() if (line.get_gid() or "").startswith("deformed")])
        shown = aspect * np.ptp(xy[:, 1]) / np.ptp(xy[:, 0])
        if case.name == "scara_pick" and name != "from above (x-y)":
            assert aspect > 1.0 and f"z stretched x{aspect:g}" in ax.get_title()
            assert shown > 0.2
        else:
            assert aspect == 1.0 and "stretched" not in ax.get_title()


def test_ring_margin_map_explains_its_markers_and_names_points_in_words(run):
    case, _, r, _ = run
    c = case.constraints
    fig = ring_margin_map_figure(r.t_s, r.equivalent_stress_Pa, r.deviation_m, r.stress_labels,
                                 ring_angles_of_case(case), c.allowable_stress_Pa, c.max_deviation_m, title=case.name)
    fig.canvas.draw()
    texts = [t.get_text() for legend in fig.legends for t in legend.get_texts()]
    assert any("most critical instant" in t for t in texts) and any("deviation peak" in t for t in texts)
    assert not any("MCC" in t for t in texts)
    for ax in fig.axes:
        assert not re.search(INTERNAL_LABEL, ax.get_title()), ax.get_title()
    polar = next(ax for ax in fig.axes if ax.name == "polar")
    assert all(t.get_fontsize() >= 8 for t in polar.get_xticklabels() + polar.get_yticklabels())
    # the radial tick labels lie outside the polygon on their ray: the polygon's largest radius near that
    # ray (its straight edges sampled densely) is below every tick
    line = polar.get_lines()[0]
    ang, rad = line.get_xdata(), line.get_ydata()
    pts = np.column_stack([rad * np.cos(ang), rad * np.sin(ang)])
    s = np.linspace(0.0, 1.0, 200)[:, None, None]
    dense = (pts[:-1][None] * (1 - s) + pts[1:][None] * s).reshape(-1, 2)
    ray = np.radians(polar.get_rlabel_position())
    near = np.abs((np.arctan2(dense[:, 1], dense[:, 0]) - ray + np.pi) % (2 * np.pi) - np.pi) < np.radians(1.5)
    assert near.any()
    ticks = [v for v in polar.get_yticks() if v <= polar.get_ylim()[1]]
    assert ticks and min(ticks) > np.hypot(*dense[near].T).max()
