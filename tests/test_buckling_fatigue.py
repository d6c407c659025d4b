"""Materials, local buckling and fatigue (issue 23): the cited rules against independent numbers, the rainflow
path against ASTM E1049's worked example, Miner's sum against the S-N curve, the frozen-cycle derivative
against finite differences, and the whole problem's totals with both constraints on."""
from __future__ import annotations

import math

import numpy as np
import openmdao.api as om
import pytest
from openmdao.utils.assert_utils import assert_check_totals

from om_flexarm.case import CaseError, load_case
from om_flexarm.components.arm_design_group import ArmDesignGroup
from om_flexarm.model.buckling import (classical_shell_stress, critical_stresses, plate_critical_stress,
                                       sp8007_knockdown, tube_critical_stress)
from om_flexarm.model.fatigue import cycle_damage, rainflow_cycles
from om_flexarm.model.materials import MATERIALS, material

PAPER = "cases/two_link_deploy.toml"


# ---------------------------------------------------------------- materials
def test_material_fills_the_raw_numbers_and_the_allowable(tmp_path):
    text = open(PAPER).read()
    for key in ("youngs_modulus_Pa = 72.0e9\n", "density_kg_m3 = 2700.0\n"):
        text = text.replace(key, "")
    text = text.replace("wall_ratio = 0.1\n", 'wall_ratio = 0.1\nmaterial = "ti6al4v"\n')
    text = text.replace("allowable_stress_Pa = 75.0e6\n", "")
    path = tmp_path / "ti.toml"
    path.write_text(text)
    case = load_case(path)
    ti = MATERIALS["ti6al4v"]
    assert all(link.youngs_modulus_Pa == 110e9 and link.density_kg_m3 == 4430.0 for link in case.links)
    assert case.constraints.allowable_stress_Pa == pytest.approx(827e6 / 1.5)
    assert ti.shear_modulus_Pa == pytest.approx(110e9 / (2 * 1.31))


def test_set_material_replaces_the_files_raw_numbers_and_a_conflict_is_one_line(tmp_path):
    case = load_case(PAPER, ['links.*.material="steel_s355"'])
    assert [l.youngs_modulus_Pa for l in case.links] == [210e9, 210e9]
    assert case.constraints.allowable_stress_Pa == 75e6          # the file gives its own
    text = open(PAPER).read().replace("wall_ratio = 0.1\n", 'wall_ratio = 0.1\nmaterial = "al6061_t6"\n', 1)
    path = tmp_path / "conflict.toml"
    path.write_text(text)
    with pytest.raises(CaseError, match=r"links\.1\.youngs_modulus_Pa: expected no value or 6\.89e\+10") as exc:
        load_case(path)
    assert "\n" not in str(exc.value)
    with pytest.raises(CaseError, match=r"links\.2\.material: expected one of al6061_t6, al7075_t6, steel_s355, "
                                        r"ti6al4v, cfrp_qi"):
        load_case(PAPER, ["links.2.material=unobtainium"])
    with pytest.raises(CaseError, match="constraints.fatigue_life_h: expected links.K.material"):
        load_case(PAPER, ["constraints.fatigue_life_h=1000"])


def test_every_material_names_its_sources():
    for m in MATERIALS.values():
        assert {"S-N"} <= {what for what, _ in m.sources} and all(src for _, src in m.sources)
        assert m.sn_exponent < 0 and m.allowable_stress_Pa <= m.yield_strength_Pa


# ---------------------------------------------------------------- buckling
@pytest.mark.parametrize("r_over_t", [100.0, 500.0, 1500.0])
def test_sp8007_knockdown_is_the_published_rule(r_over_t):
    # NASA SP-8007 (1968), eqs. for axial compression and bending, written out here from the monograph
    phi = math.sqrt(r_over_t) / 16.0
    assert sp8007_knockdown(r_over_t, "axial") == pytest.approx(1.0 - 0.901 * (1.0 - math.exp(-phi)), rel=1e-14)
    assert sp8007_knockdown(r_over_t, "bending") == pytest.approx(1.0 - 0.731 * (1.0 - math.exp(-phi)), rel=1e-14)


def test_sp8007_knockdown_against_the_design_curve_readings():
    # SP-8007 Fig. 3 (axial compression): about 0.58 at R/t = 100, 0.36 at 400, 0.22 at 1000 (read off the curve)
    for r_over_t, read in ((100.0, 0.58), (400.0, 0.36), (1000.0, 0.22)):
        assert sp8007_knockdown(r_over_t) == pytest.approx(read, abs=0.02)


def test_classical_shell_and_plate_buckling_stresses():
    E, nu, R, t = 70e9, 0.3, 0.05, 0.5e-3
    # Timoshenko and Gere: sigma_cl = E t / (R sqrt(3 (1 - nu^2))) = 0.605 E t / R for nu = 0.3
    assert classical_shell_stress(E, nu, R, t) == pytest.approx(0.6052 * E * t / R, rel=1e-4)
    # k = 4: sigma_cr = 4 pi^2 E / (12 (1 - nu^2)) (t/b)^2 = 3.615 E (t/b)^2 for nu = 0.3
    assert plate_critical_stress(E, nu, 1e-3, 0.04) == pytest.approx(3.6152 * E * (1e-3 / 0.04) ** 2, rel=1e-4)
    D = 2 * R + t
    assert tube_critical_stress(E, nu, D, t) == pytest.approx(sp8007_knockdown(R / t) * 0.6052 * E * t / R, rel=1e-4)


def test_rectangular_walls_take_the_plate_stress_of_their_side(tmp_path):
    case = load_case("cases/scara_pick.toml", ['links.1.section="rectangular"', "links.1.aspect_ratio=2.0"])
    crit = critical_stresses(case)
    labels = case.stress_labels
    link = case.links[0]
    D = case.initial_diameters_m[0]
    t, E, nu = link.wall_ratio * D, link.youngs_modulus_Pa, link.poisson_ratio
    flange = 4 * math.pi**2 * E / (12 * (1 - nu**2)) * (t / (2 * D - t)) ** 2      # width 2 D, along z
    web = 4 * math.pi**2 * E / (12 * (1 - nu**2)) * (t / (D - t)) ** 2
    by_label = dict(zip(labels, crit))
    assert by_label["L1E1N0-top"] == pytest.approx(flange, rel=1e-12)
    assert by_label["L1E1N0-+z"] == pytest.approx(web, rel=1e-12)
    assert by_label["L1E1N0-top+z"] == pytest.approx(min(flange, web), rel=1e-12)


# ---------------------------------------------------------------- fatigue
def test_rainflow_counts_astm_e1049_worked_example():
    # ASTM E1049-85, Fig. 6 / Table 4: the sequence -2, 1, -3, 5, -1, 3, -4, 4, -2 counts as ranges
    # 3: 0.5, 4: 1.5, 6: 0.5, 8: 1.0, 9: 0.5 cycles
    history = np.array([-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0])
    cycles = rainflow_cycles(history)
    counted = {}
    for r, n in zip(cycles.ranges(history), cycles.count):
        counted[float(r)] = counted.get(float(r), 0.0) + float(n)
    assert counted == {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}


def test_miner_sum_of_constant_amplitude_history_is_n_over_nf():
    m = material("al7075_t6")
    amplitude, n = 120e6, 7
    t = np.linspace(0.0, n, 40 * n + 1)
    history = amplitude * np.sin(2 * np.pi * t)
    nf = 0.5 * (amplitude / 1466e6) ** (1.0 / -0.143)             # Basquin, Dowling's constants for 7075-T6
    damage = cycle_damage(history, rainflow_cycles(history, repeated=True), m)
    assert damage == pytest.approx(n / nf, rel=1e-9)
    # a tensile mean: Goodman's equivalent amplitude sigma_a / (1 - sigma_m / sigma_u)
    mean = 100e6
    shifted = cycle_damage(history + mean, rainflow_cycles(history + mean, repeated=True), m)
    sar = amplitude / (1.0 - mean / 538e6)
    assert shifted == pytest.approx(n / (0.5 * (sar / 1466e6) ** (1.0 / -0.143)), rel=1e-9)


def test_frozen_cycle_damage_gradient_agrees_with_finite_differences():
    m = material("al6061_t6")
    rng = np.random.default_rng(3)
    history = 1e7 + np.cumsum(rng.normal(size=80)) * 4e6
    cycles = rainflow_cycles(history, repeated=True)
    damage, grad = cycle_damage(history, cycles, m, gradient=True)
    h = 1e-4 * np.std(history)
    fd = np.empty_like(history)
    for i in range(history.size):
        e = np.zeros_like(history)
        e[i] = h
        up, down = history + e, history - e
        # re-extracting the cycles at every step: the cycle set is stable at this step, so FD agrees
        fd[i] = (cycle_damage(up, rainflow_cycles(up, True), m) - cycle_damage(down, rainflow_cycles(down, True), m)) / (2 * h)
    assert damage > 0
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-8 * np.abs(grad).max())
    assert np.count_nonzero(grad) <= 2 * len(cycles.count)     # only the turning points move the damage


# ---------------------------------------------------------------- the whole problem
def _problem(case, derivatives="exact"):
    prob = om.Problem()
    prob.model.add_subsystem("arm", ArmDesignGroup(case=case, derivatives=derivatives, aggregation="ks"))
    prob.setup(force_alloc_complex=True)
    prob.run_model()
    return prob


def test_defaults_add_nothing_to_the_problem():
    prob = _problem(load_case(PAPER, ["simulation.n_time_points=21"]), derivatives="fd-partials")
    arm = prob.model.arm
    assert not hasattr(arm, "buckling") and not hasattr(arm, "fatigue")
    assert prob.get_val("arm.histories.g").shape == (2 * 16 + 1, 21)
    assert set(prob.model.get_constraints()) == {"arm.aggregate.KS"}


def test_check_totals_with_buckling_and_fatigue_on():
    # steel (Eurocode's m = 3 line): a life of order 1e5 h at the initial design, so the constraint is not ~1
    base = ["simulation.n_time_points=41", 'links.*.material="steel_s355"', "constraints.local_buckling=true"]
    probe = _problem(load_case(PAPER, base + ["constraints.fatigue_life_h=1.0"]))
    damage_rate = 1.0 - probe.get_val("arm.fatigue.g")                   # required 1 h x cycles per hour x D
    life_h = float(1.0 / damage_rate.max())
    assert 1e3 < life_h < 1e8
    # a requirement of half the life: g is of order one (1 - 0.5 at the critical point)
    case = load_case(PAPER, base + [f"constraints.fatigue_life_h={0.5 * life_h!r}"])
    prob = _problem(case)
    assert prob.get_val("arm.fatigue.g").min() == pytest.approx(0.5, rel=1e-9)
    assert prob.get_val("arm.histories.g").shape == (3 * 16 + 1, 41)
    data = prob.check_totals(of=["arm.aggregate.KS", "arm.fatigue.g"], wrt=["arm.design.D"], method="fd",
                             form="central", step=1e-5, step_calc="rel_element", out_stream=None)
    assert_check_totals(data, atol=1e-6, rtol=2e-3)


@pytest.mark.slow
def test_check_totals_spatial_free_walls_with_buckling_and_fatigue_on():
    # the SCARA with free walls: the buckling stress depends on t/D (a design variable), the normal stress of the
    # spatial recovery feeds both constraints
    base = ["simulation.n_time_points=21", 'design.wall="free"', 'links.*.material="steel_s355"',
            "constraints.local_buckling=true"]
    probe = _problem(load_case("cases/scara_pick.toml", base + ["constraints.fatigue_life_h=1.0"]),
                     derivatives="fd-partials")
    life_h = float(1.0 / (1.0 - probe.get_val("arm.fatigue.g")).max())
    case = load_case("cases/scara_pick.toml", base + [f"constraints.fatigue_life_h={0.5 * life_h!r}"])
    prob = _problem(case, derivatives="fd-partials")    # free walls: FD of the simulation, analytic elsewhere
    assert prob.get_val("arm.fatigue.g").min() == pytest.approx(0.5, rel=1e-6)
    # thinner walls buckle at a lower stress: the buckling stress moves with the wall variables
    x = case.initial_diameters_m.copy()
    x[case.n_outer_dimensions:] *= 0.5
    assert np.all(critical_stresses(case, x) < 0.75 * prob.get_val("arm.buckling.sigma_cr"))
    data = prob.check_totals(of=["arm.aggregate.KS", "arm.fatigue.g"], wrt=["arm.design.D"], method="fd",
                             form="central", step=1e-5, step_calc="rel_element", out_stream=None)
    assert_check_totals(data, atol=1e-6, rtol=2e-3)


def test_free_wall_scara_optimum_reports_a_non_negative_buckling_margin():
    # the free-wall SCARA optimum in 6061-T6 (docs/buildable.md: D/t up to 175); its buckling margin on the fine
    # grid against the closed form of SP-8007 evaluated here from D and t
    from om_flexarm.problem.run import fine_grid_check
    case = load_case("cases/scara_pick.toml", ['design.wall="free"', 'links.*.material="al6061_t6"'])
    x = np.array([87.56344111159243, 65.40650666100338, 42.75563955877954, 26.09157332541241,
                  0.5, 0.5, 0.5, 0.5]) * 1e-3
    check = fine_grid_check(case, x, keep_stress=True)
    sigma = check["_normal_stress"]
    E, nu = 68.9e9, 0.33
    crit = []
    for k, link in enumerate(case.links):
        for e in range(link.n_elements):
            D, t = x[2 * k + e // (link.n_elements // 2)], x[4 + 2 * k + e // (link.n_elements // 2)]
            R = (D - t) / 2
            gamma = 1 - 0.901 * (1 - math.exp(-math.sqrt(R / t) / 16))
            crit += [gamma * E * t / (R * math.sqrt(3 * (1 - nu**2)))] * (2 * link.n_ring)
    expected = 1 - np.max(np.maximum(0.0, -sigma) / np.asarray(crit)[None, :])
    assert check["buckling_margin_min"] == pytest.approx(expected, rel=1e-12)
    assert 0.0 <= check["buckling_margin_min"] < 0.99       # non-negative, and thin enough to be far from 1


def test_the_buildable_scara_optimum_signs_off_on_the_fine_grid():
    # cases/scara_buildable.toml's catalog optimum (benchmarks/buildable_results.json, docs/buildable.md): on the
    # ten times finer grid its buckling margin is non-negative (SP-8007's closed form from D and t, evaluated
    # here), its fatigue life meets the 40 000 h the case requires, and its drives meet their torque-speed line,
    # RMS torque and speed (the catalog's numbers, read here)
    import dataclasses
    from om_flexarm.model.fatigue import fatigue_check
    from om_flexarm.problem.run import fine_grid_check
    case = load_case("cases/scara_buildable.toml")
    case = dataclasses.replace(case, drives=case.drives.fixed_to(["AK10-9", "AK80-9"]))
    x = np.array([75.22069295207015, 58.90165578175943, 41.86963539592831, 25.22400248861003,
                  0.5, 0.5, 0.5, 0.5]) * 1e-3
    check = fine_grid_check(case, x, keep_stress=True)
    sigma = check["_normal_stress"]
    E, nu = 68.9e9, 0.33                                   # 6061-T6 (MIL-HDBK-5J)
    crit = []
    for k, link in enumerate(case.links):
        for e in range(link.n_elements):
            D, t = x[2 * k + e // (link.n_elements // 2)], x[4 + 2 * k + e // (link.n_elements // 2)]
            R = (D - t) / 2
            gamma = 1 - 0.901 * (1 - math.exp(-math.sqrt(R / t) / 16))
            crit += [gamma * E * t / (R * math.sqrt(3 * (1 - nu**2)))] * (2 * link.n_ring)
    margin = 1 - np.max(np.maximum(0.0, -sigma) / np.asarray(crit)[None, :])
    assert check["buckling_margin_min"] == pytest.approx(margin, rel=1e-12) and margin >= 0.0
    assert case.constraints.fatigue_life_h == 40000.0 and case.cycles_per_hour == 3600.0
    assert fatigue_check(case, [sigma])["fatigue_life_h"] >= case.constraints.fatigue_life_h
    use = check["drive_usage"]
    for j, name in enumerate(["AK10-9", "AK80-9"]):
        u = case.drives.catalog.unit(name)
        assert use["line"][j] <= 1.0 and use["rms"][j] <= u.rated_torque_Nm and use["speed"][j] <= u.max_speed_rad_s
        assert use["peak"][j] <= u.peak_torque_Nm
    assert check["fine_constraint_min"] >= 0.0             # every constraint of the case, the deviation active


@pytest.mark.parametrize("wall", ["ratio", "free"])
def test_spatial_normal_stress_output_partials_by_complex_step(wall):
    import om_flexarm as fa
    from om_flexarm.components import SpatialResponseRecovery
    from openmdao.utils.assert_utils import assert_check_partials
    case = load_case("cases/scara_pick.toml", ["simulation.n_time_points=11", "simulation.max_step_s=5e-4",
                                               f'design.wall="{wall}"', 'links.2.section="rectangular"'])
    r = fa.simulate(case)
    U = np.concatenate([d.reshape(len(r.t_s), -1) for d in r.nodal_displacements], axis=1)
    p = om.Problem(reports=False)
    p.model.add_subsystem("recovery", SpatialResponseRecovery(case=case, normal_stress=True), promotes=["*"])
    p.setup(force_alloc_complex=True)
    p.set_val("theta", r.theta_rad)
    p.set_val("nodal_displacements", U)
    p.run_model()
    # the output is the core's normal stress (axial force and biaxial bending), not the von Mises stress
    assert np.max(np.abs(p.get_val("normal_stress") - r.stress_Pa)) < 1e-9 * np.max(np.abs(r.stress_Pa))
    data = p.check_partials(method="cs", includes=["*recovery*"], out_stream=None)
    normal = {c: {k: v for k, v in d.items() if k[0] == "normal_stress"} for c, d in data.items()}
    assert {("normal_stress", "D"), ("normal_stress", "nodal_displacements")} <= set(normal["recovery"])
    assert_check_partials(normal, atol=1e-8, rtol=1e-8)


# ---------------------------------------------------------------- on by default for designed tubes
def test_local_buckling_is_a_constraint_by_default_and_the_papers_cases_say_false(tmp_path):
    from pathlib import Path
    for name in ("two_link_deploy", "two_link_deploy_horizontal", "two_link_deploy_spatial"):
        path = Path("cases") / f"{name}.toml"
        assert "\nlocal_buckling = false" in path.read_text(), name          # named, as basis = "clamped-free"
        assert load_case(path).constraints.local_buckling is False
    for name in ("scara_pick", "articulated_3dof", "two_link_pick_and_place", "scara_buildable"):
        assert load_case(f"cases/{name}.toml").constraints.local_buckling is True, name
    # the paper's file without the line: the default turns the buckling rows of the histories on
    text = Path(PAPER).read_text()
    copy = tmp_path / "paper_default.toml"
    copy.write_text("\n".join(line for line in text.splitlines() if not line.startswith("local_buckling")) + "\n")
    case = load_case(copy, ["simulation.n_time_points=21"])
    assert case.constraints.local_buckling is True
    prob = _problem(case, derivatives="fd-partials")
    assert prob.get_val("arm.histories.g").shape == (3 * 16 + 1, 21)      # stresses, deviation, buckling
    sigma_cr = prob.get_val("arm.buckling.sigma_cr")
    np.testing.assert_allclose(sigma_cr, critical_stresses(case), rtol=1e-12)


def test_a_given_section_is_not_checked_for_buckling():
    from om_flexarm.model.buckling import NOT_CHECKED_PA
    case = load_case("cases/scara_pick.toml", ['links.2.section="given"', "links.2.outer_diameters_m=[]",
                                               "links.2.area_m2=4.5e-4", "links.2.Iy_m4=7.4e-8", "links.2.Iz_m4=7.4e-8",
                                               "links.2.J_m4=1.48e-7", "links.2.torsion_shear_radius_m=0.02",
                                               "links.2.stress_points_m=[[0.02,0.0],[0.0,0.02],[-0.02,0.0],[0.0,-0.02]]"])
    assert case.constraints.local_buckling is True
    s = critical_stresses(case)
    n1 = 2 * case.links[0].n_elements * len(case.links[0].point_labels)
    assert np.all(s[:n1] < 1e11) and np.all(s[n1:] == NOT_CHECKED_PA)


def test_check_totals_spatial_exact_with_the_default_buckling_constraint():
    # the SCARA as shipped (buckling on by default) with exact derivatives: the buckling rows are in the KS of
    # the whole problem and its totals agree with finite differences
    case = load_case("cases/scara_pick.toml", ["simulation.n_time_points=11", "simulation.max_step_s=5e-4",
                                               'links.*.basis="clamped-free"'])   # rk4 stable at this step
    prob = _problem(case, derivatives="exact")
    n_s = len(case.stress_labels)
    assert prob.get_val("arm.histories.g").shape == (3 * n_s + 1, 11)    # stress limits, deviation, buckling
    data = prob.check_totals(of=["arm.aggregate.KS"], wrt=["arm.design.D"], method="fd", form="central", step=1e-6,
                             step_calc="rel_element", out_stream=None)
    assert_check_totals(data, atol=1e-6, rtol=1e-5)


def test_the_margin_map_shows_the_buckling_margin_of_every_design(tmp_path):
    # the paper's case (buckling reported only): the map's buckling row is the smallest margin over the stress
    # points at every instant, here against SP-8007's closed form from D and t = 0.1 D
    import om_flexarm as fa
    from om_flexarm.figures.margin_map import BUCKLING_ROW, buckling_margin_history, margin_map_figure
    from om_flexarm.model.buckling import DEFAULT_POISSON
    case = load_case(PAPER, ["simulation.n_time_points=21"])
    d = case.initial_diameters_m * 0.8
    r = fa.simulate(case, d)
    crit = []
    for k, link in enumerate(case.links):
        for e in range(link.n_elements):
            D = d[2 * k + e // (link.n_elements // 2)]
            t = 0.1 * D
            R = (D - t) / 2
            gamma = 1 - 0.901 * (1 - math.exp(-math.sqrt(R / t) / 16))
            crit += [gamma * link.youngs_modulus_Pa * t / (R * math.sqrt(3 * (1 - DEFAULT_POISSON**2)))] * 4
    expected = 1 - np.max(np.maximum(0.0, -r.stress_Pa) / np.asarray(crit)[None, :], axis=1)
    history = buckling_margin_history(case, r, d)
    np.testing.assert_allclose(history, expected, rtol=1e-12)
    assert 0.99 < history.min() < 1.0
    c = case.constraints
    fig = margin_map_figure(r.t_s, r.stress_Pa, r.deviation_m, r.stress_labels, c.allowable_stress_Pa,
                            c.max_deviation_m, buckling_margin=history)
    ax = fig.axes[0]
    labels = [tick.get_text() for tick in ax.get_yticklabels()]
    assert labels[-2:] == ["deviation", BUCKLING_ROW] and len(labels) == len(r.stress_labels) + 2
    np.testing.assert_allclose(ax.images[0].get_array()[-1], 1.0 - history, rtol=1e-12)
    from om_flexarm.figures.arm_figures import arm_figures
    files = arm_figures(case, d, tmp_path)                 # the map of `simulate --figures`, with the row
    assert [f.name for f in files] == ["filmstrip.png", "margin_map.png"] and files[1].stat().st_size > 0


@pytest.mark.slow       # about a minute on a shared machine
def test_check_totals_of_the_buildable_scara_drives_free_walls_and_buckling():
    # cases/scara_buildable.toml's problem (sized drives, free walls, the buckling and fatigue constraints, moving
    # mass) on a short grid: every constraint of the whole problem (KS of the histories with their buckling rows,
    # the fatigue margins, the drive limits' KS, RMS and speed margins) against central differences.  Its 6061-T6
    # lives (1e13 h) leave the fatigue margin at 1 - 4e-9 with derivatives of that size: in steel (Eurocode's
    # m = 3 line) with half the life required the fatigue margin is 0.5 at the critical point
    import om_flexarm as fa
    short = ["simulation.n_time_points=11", "simulation.max_step_s=5e-4", 'links.*.basis="clamped-free"']
    shipped = fa.load_case("cases/scara_buildable.toml", short)
    assert shipped.constraints.local_buckling and shipped.drives is not None
    assert shipped.constraints.fatigue_life_h > 0 and {link.material for link in shipped.links} == {"al6061_t6"}
    steel = short + ['links.*.material="steel_s355"']
    probe = fa.build_problem(fa.load_case("cases/scara_buildable.toml", steel + ["constraints.fatigue_life_h=1.0"]),
                             "ks", derivatives="fd-partials")
    probe.run_model()
    life_h = float(1.0 / (1.0 - probe.get_val("fatigue.g")).max())
    case = fa.load_case("cases/scara_buildable.toml", steel + [f"constraints.fatigue_life_h={0.5 * life_h!r}"])
    prob = fa.build_problem(case, "ks", derivatives="fd-partials")
    prob.run_model()
    assert prob.get_val("fatigue.g").min() == pytest.approx(0.5, rel=1e-6)
    assert prob.get_val("histories.g").shape[0] == 3 * len(case.stress_labels) + 1
    data = prob.check_totals(method="fd", form="central", step=1e-6, step_calc="rel_element", out_stream=None)
    assert {("aggregate.KS", "design.D"), ("fatigue.g", "design.D"), ("fatigue.g", "design.T_drive"),
            ("drive_aggregate.KS", "design.T_drive"), ("drive_limits.g_rms", "design.D"),
            ("drive_limits.g_speed", "design.T_drive")} <= set(data)
    assert_check_totals(data, atol=1e-6, rtol=1e-4)


def test_simulate_reports_every_designs_buckling_margin_and_fatigue_life(repo_root, capsys):
    """`simulate --json` of every design (issue 23): per task the buckling margin 1 - max compressive stress /
    sigma_cr over the samples, sigma_cr from critical_stresses (checked against SP-8007 above), and the fatigue
    life of one duty cycle of all tasks when the links name a material; a note when they do not."""
    import json

    import om_flexarm as fa
    from om_flexarm.cli import main
    pick = repo_root / "cases" / "two_link_pick_and_place.toml"
    fast = ["simulation.n_time_points=41"]
    args = [a for o in fast for a in ("--set", o)]
    assert main(["simulate", str(pick), *args, "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fatigue_life_h"] is None and "no link names a material" in doc["fatigue_note"]
    case = load_case(pick, fast)
    d = case.initial_diameters_m
    crit = critical_stresses(case, d)
    for name, summary in doc["tasks"].items():
        r = fa.simulate(case.for_task(name))
        expected = 1.0 - np.max(np.maximum(0.0, -r.stress_Pa) / crit[None, :])
        assert 0.0 < expected < 1.0                    # compressed somewhere, far from buckling
        assert summary["buckling_margin_min"] == pytest.approx(expected, rel=1e-12)
    assert main(["simulate", str(pick), *args, "--set", 'links.*.material="al6061_t6"', "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["fatigue_life_h"] > 0 and doc["fatigue_critical_point"] in case.stress_labels
