"""[drives]: the catalog format, the fitted law, the drives in the model and their limits (issue 23)."""
import dataclasses
import json
import re

import numpy as np
import openmdao.api as om
import pytest
from openmdao.utils.assert_utils import assert_check_partials, assert_check_totals

import om_flexarm as fa
from om_flexarm.case import CaseError
from om_flexarm.case.drives import CATALOG_DIR, load_catalog, shipped_catalogs, torque_speed_demand
from om_flexarm.cli import main
from om_flexarm.components import DriveLimits
from om_flexarm.problem.run import fine_case

CASE = "cases/two_link_deploy.toml"
SCARA = "cases/scara_pick.toml"
DRIVES = ['drives.catalog="cubemars_ak"']

UNIT = """
[[drive]]
name = "{name}"
rated_torque_Nm = {rated}
peak_torque_Nm = {peak}
max_speed_rad_s = 30.0
mass_kg = {mass}
rotor_inertia_kg_m2 = 1e-3
source = "test"
"""


def _catalog(tmp_path, units=(("A", 5.0, 10.0, 0.5), ("B", 20.0, 40.0, 1.0)), head='[catalog]\nname = "t"\n'):
    path = tmp_path / "cat.toml"
    path.write_text(head + "".join(UNIT.format(name=n, rated=r, peak=p, mass=m) for n, r, p, m in units))
    return path


def test_the_shipped_catalogs_load_and_every_row_names_its_source():
    assert "cubemars_ak" in shipped_catalogs()
    for name in shipped_catalogs():
        catalog = load_catalog(CATALOG_DIR / f"{name}.toml")
        assert len(catalog.units) >= 2 and catalog.source
        for u in catalog.units:
            assert u.source.strip() and u.peak_torque_Nm >= u.rated_torque_Nm > 0 and u.mass_kg > 0


@pytest.mark.parametrize("edit, where", [
    (lambda t: t.replace("rated_torque_Nm = 5.0\n", "", 1), r"drive\.1\.rated_torque_Nm: missing key"),
    (lambda t: t.replace("peak_torque_Nm = 10.0", "peak_torque_Nm = 1.0", 1), r"drive\.1\.peak_torque_Nm: expected at least"),
    (lambda t: t.replace('name = "B"', 'name = "A"'), r"drive\.2\.name: expected a name no other unit has"),
    (lambda t: t.replace("mass_kg = 0.5", "mass_kg = -0.5"), r"drive\.1\.mass_kg: expected a number"),
    (lambda t: t.replace("mass_kg = 0.5", "mass_kg = 0.5\ncolour = 1"), r"drive\.1\.colour: unknown key"),
    (lambda t: t.replace('source = "test"', 'source = ""', 1), r"drive\.1\.source: expected where"),
    (lambda t: t.split("[[drive]]")[0] + "[[drive]]" + t.split("[[drive]]")[1], r"drive: expected two or more"),
    (lambda t: t.replace("[catalog]", "[catalog", 1), r"not valid TOML"),
    (lambda t: t.replace("rated_torque_Nm = 20.0", "rated_torque_Nm = 5.0"), r"at least two different rated"),
])
def test_a_malformed_catalog_is_one_line_naming_the_key(tmp_path, edit, where):
    path = _catalog(tmp_path)
    path.write_text(edit(path.read_text()))
    with pytest.raises(CaseError) as err:
        load_catalog(path)
    message = str(err.value)
    assert "\n" not in message and message.startswith(str(path)) and re.search(where, message), message


def test_a_case_names_a_catalog_or_is_refused_in_one_line():
    with pytest.raises(CaseError, match=r"drives\.catalog: expected a shipped catalog \(cubemars_ak"):
        fa.load_case(CASE, ['drives.catalog="no_such"'])
    with pytest.raises(CaseError, match=r"drives\.units: expected catalog units"):
        fa.load_case(CASE, DRIVES + ['drives.units=["AK80-9", "XYZ"]'])
    with pytest.raises(CaseError, match=r"drives\.units: expected a unit for every joint with mode 'fixed'"):
        fa.load_case(CASE, DRIVES + ['drives.mode="fixed"'])
    with pytest.raises(CaseError, match=r"design\.objective: expected 'link-weight' without a \[drives\]"):
        fa.load_case(CASE, ['design.objective="moving-mass"'])


def test_the_law_is_the_least_squares_power_law_of_the_catalog():
    case = fa.load_case(CASE, DRIVES)
    units = case.drives.catalog.units
    x = np.log([u.rated_torque_Nm for u in units])
    for quantity in ("mass_kg", "rotor_inertia_kg_m2", "peak_torque_Nm", "max_speed_rad_s"):
        z = np.log([getattr(u, quantity) for u in units])
        # the normal equations of z = ln a + b x, solved by hand
        b = np.sum((x - x.mean()) * (z - z.mean())) / np.sum((x - x.mean()) ** 2)
        ln_a = z.mean() - b * x.mean()
        law = case.drives.law.laws[quantity]
        assert law.b == pytest.approx(b, rel=1e-12, abs=1e-12) and law.a == pytest.approx(np.exp(ln_a), rel=1e-12)
        T = 13.0
        assert case.drives.law(quantity, T) == pytest.approx(np.exp(ln_a) * T**b, rel=1e-12)


def _law(case, quantity, T):
    units = case.drives.catalog.units
    x, z = np.log([u.rated_torque_Nm for u in units]), np.log([getattr(u, quantity) for u in units])
    b, ln_a = np.polyfit(x, z, 1)
    return np.exp(ln_a) * np.asarray(T) ** b


def test_drive_masses_sit_at_the_previous_link_tip_in_both_model_kinds():
    for path, tip_is_drive in ((CASE, "true"), (SCARA, "false")):
        case = fa.load_case(path, DRIVES + [f"drives.tip_mass_is_drive={tip_is_drive}"]).with_drive_sizes([30.0, 7.0])
        own = 0.0 if tip_is_drive == "true" else 2.0       # both cases' link 1 carries 2 kg
        tips = [link.tip.mass_kg for link in case.arm().links] if case.is_spatial else \
            [link.tip_mass_kg for link in case.arm().links]
        assert tips[0] == pytest.approx(own + _law(case, "mass_kg", 7.0), abs=1e-12)    # joint 2's drive
        assert tips[1] == pytest.approx(1.0, abs=0)                                       # the end effector


def test_drives_fixed_at_todays_tip_mass_change_nothing(tmp_path):
    """A catalog unit of 2 kg at the elbow, the base's anything: the simulation is today's, bit for bit."""
    path = _catalog(tmp_path, (("base", 50.0, 100.0, 3.0), ("elbow", 5.0, 10.0, 2.0)))
    case = fa.load_case(CASE, ["simulation.n_time_points=41"])
    fixed = fa.load_case(CASE, ["simulation.n_time_points=41", f'drives.catalog="{path}"', 'drives.mode="fixed"',
                                'drives.units=["base", "elbow"]'])
    assert fixed.tip_masses_kg == case.tip_masses_kg == (2.0, 1.0)
    a, b = case.simulate(), fixed.simulate()
    assert np.array_equal(a.torques_Nm, b.torques_Nm) and np.array_equal(a.stress_Pa, b.stress_Pa)


def test_no_drives_table_leaves_the_problem_as_it_was():
    case = fa.load_case(CASE)
    assert case.drives is None and case.design.objective == "link-weight"
    prob = fa.build_problem(case, "ks")
    prob.final_setup()
    assert set(prob.model.get_design_vars()) == {"design.D"}
    assert list(prob.model.get_objectives()) == ["geometry.weight"]
    assert not any("drive" in name for name in prob.model.get_constraints())
    assert not hasattr(prob.model, "drive_sizing")


def test_drive_limits_partials():
    rng = np.random.default_rng(3)
    n_t, n = 9, 2
    prob = om.Problem(reports=False)
    prob.model.add_subsystem("c", DriveLimits(theta_dot=rng.normal(size=(n_t, n)), theta_ddot=rng.normal(size=(n_t, n))))
    prob.setup(force_alloc_complex=True)
    prob.set_val("c.torque", rng.normal(size=(n_t, n)) * 5)
    for name, value in (("peak_torque", [12.0, 7.0]), ("rated_torque_limit", [4.0, 3.0]),
                        ("rotor_inertia", [0.2, 0.05]), ("max_speed", [3.0, 4.0])):
        prob.set_val(f"c.{name}", value)
    prob.run_model()
    assert_check_partials(prob.check_partials(method="cs", out_stream=None), atol=1e-10, rtol=1e-10)


def test_the_problem_with_drive_design_variables_passes_check_totals():
    case = fa.load_case(CASE, DRIVES + ['design.objective="moving-mass"', "simulation.n_time_points=51"])
    prob = fa.build_problem(case, "ks", derivatives="fd-partials")
    prob.run_model()
    assert "design.T_drive" in prob.model.get_design_vars()
    data = prob.check_totals(method="fd", form="central", step=1e-6, step_calc="rel_element", out_stream=None)
    assert ("drive_aggregate.KS", "design.T_drive") in data and ("drive_limits.g_rms", "design.D") in data
    assert_check_totals(data, atol=1e-6, rtol=1e-4)


@pytest.fixture(scope="module")
def optimum():
    case = fa.load_case(CASE, DRIVES + ['design.objective="moving-mass"', "simulation.n_time_points=101"])
    prob = fa.build_problem(case, "ks-adaptive", derivatives="exact")
    result = fa.run_problem(prob)
    return case, prob, result


def test_at_the_optimum_the_simulated_masses_are_the_sized_drives(optimum):
    case, prob, result = optimum
    assert result.success, result.message
    assert result.objective == "moving-mass"
    T = prob.get_val("design.T_drive", units="N*m")
    D = prob.get_val("design.D", units="m")
    mass, J = _law(case, "mass_kg", T), _law(case, "rotor_inertia_kg_m2", T)
    # what the simulation component simulated at the optimum
    arm = prob.model.simulation._sized_case().arm(D)
    assert abs(arm.links[0].tip_mass_kg - mass[1]) <= 1e-9      # drive 2 at link 1's tip
    assert arm.links[1].tip_mass_kg == 1.0                        # the end effector
    assert np.allclose(prob.get_val("drive_limits.rotor_inertia"), J, rtol=0, atol=1e-9)
    assert np.allclose(prob.get_val("drive_sizing.mass"), mass, rtol=0, atol=1e-9)
    assert np.allclose([d["mass_kg"] for d in result.drives], mass, rtol=0, atol=1e-9)
    assert result.objective_N == pytest.approx(result.weight_N + 9.81 * mass.sum(), rel=1e-12)


def _limits_hold_on_the_fine_grid(case, T, D):
    """Every drive limit of the law's drives at rated torques T, in every task of the case, re-simulated on
    the ten times finer grid, from the law fitted here (not the code's)."""
    sized = case.with_drive_sizes(T)
    peak, J, speed = (_law(case, q, T) for q in ("peak_torque_Nm", "rotor_inertia_kg_m2", "max_speed_rad_s"))
    for k in range(len(case.task_list)):
        task = fine_case(sized.for_task(k))
        r = task.simulate(D)
        _, qd, qdd = task.make_trajectory().joint_motion(r.t_s)
        tau = r.torques_Nm + J * qdd
        w = np.full(len(tau), 1.0 / (len(tau) - 1))
        w[[0, -1]] *= 0.5
        assert np.all(np.max(np.abs(tau), axis=0) <= peak * (1 + 1e-3))
        # the torque-speed line: |tau| <= peak (1 - |w| / w0) at every instant
        assert np.all(np.max(np.abs(tau) / peak + np.abs(qd) / speed, axis=0) <= 1 + 1e-3)
        assert np.all(np.sqrt(w @ tau**2) <= T * (1 + 1e-3))     # the RMS limit is the rated torque
        assert np.all(np.max(np.abs(qd), axis=0) <= speed)


def test_at_the_optimum_every_drive_limit_holds_on_the_fine_grid(optimum):
    case, prob, result = optimum
    T = prob.get_val("design.T_drive", units="N*m")
    _limits_hold_on_the_fine_grid(case, T, prob.get_val("design.D", units="m"))
    assert result.fine_constraint_min > -1e-3
    used = [d["rms_torque_used"] for d in result.drives]
    assert max(u / t for u, t in zip(used, T)) > 0.99        # a drive is sized by its RMS torque


def test_optimize_drives_needs_a_drives_table(capsys):
    assert main(["optimize", CASE, "--drives", "catalog", "--json"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--drives: expected a case with a [drives] table" in err[0]


def test_the_snap_takes_the_lightest_unit_that_meets_every_limit(tmp_path):
    from om_flexarm.case.drives import smallest_units
    catalog = load_catalog(_catalog(tmp_path, (("light", 5.0, 10.0, 0.5), ("mid", 20.0, 40.0, 1.0),
                                               ("heavy", 50.0, 100.0, 2.0))))
    # rotor inertia 1e-3 for every unit: an acceleration of 1000 rad/s^2 adds 1 N m to the peak
    demands = [(lambda J, w0: 9.0 + 1000.0 * J, lambda J: 4.0, 10.0),     # peak 10 <= 10: light
               (lambda J, w0: 9.5 + 1000.0 * J, lambda J: 4.0, 10.0),     # peak 10.5 > 10: mid
               (lambda J, w0: 20.0, lambda J: 21.0, 10.0),                # rms 21 > 20: heavy
               (lambda J, w0: 5.0, lambda J: 1.0, 31.0),                  # every unit too slow (30 rad/s)
               (lambda J, w0: 101.0, lambda J: 1.0, 1.0),                 # beyond every peak
               # 5 N m at 20 of the units' 30 rad/s: the line leaves 10 / 3 N m of the light unit's 10
               (lambda J, w0: torque_speed_demand([5.0], [20.0], w0), lambda J: 1.0, 20.0)]
    assert smallest_units(catalog, demands) == ("light", "mid", "heavy", None, None, "mid")


def test_the_torque_speed_demand_is_the_peak_on_the_straight_line_to_the_no_load_speed():
    # |tau| <= peak (1 - |w| / w0): 6 N m at half the no-load speed needs 12 N m, 2 N m at standstill 2 N m
    assert torque_speed_demand([2.0, -6.0, 1.0], [0.0, -5.0, 7.5], 10.0) == pytest.approx(12.0, rel=1e-15)
    assert torque_speed_demand([0.0, 1.0], [10.0, 2.0], 10.0) == pytest.approx(1.25, rel=1e-15)  # no torque at w0
    assert torque_speed_demand([0.0, 1e-9], [0.0, 10.0], 10.0) == np.inf     # a torque at the no-load speed


@pytest.mark.slow
def test_optimize_drives_catalog_reports_both_designs(capsys):
    """About a minute: the continuous optimum, the snap, the re-optimisation (docs/buildable.md's numbers)."""
    code = main(["optimize", CASE, "--derivatives", "exact", "--json", "--quiet", "--drives", "catalog",
                 "--set", DRIVES[0], "--set", 'design.objective="moving-mass"'])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["success"] and out["objective"] == "moving-mass"
    units = {u.name: u for u in fa.load_case(CASE, DRIVES).drives.catalog.units}
    for d in out["drives"]:
        u = units[d["name"]]                       # a catalog unit, within its limits
        assert d["mass_kg"] == u.mass_kg and d["rated_torque_Nm"] == u.rated_torque_Nm
        assert d["peak_torque_used"] <= u.peak_torque_Nm * (1 + 1e-3)
        assert d["rms_torque_used"] <= u.rated_torque_Nm * (1 + 1e-3)
        assert d["peak_speed_used_rad_s"] <= u.max_speed_rad_s
        assert d["torque_speed_used"] <= 1 + 1e-3          # within the unit's torque-speed line
    continuous = out["continuous_design"]
    assert all(d["sized"] and d["name"].startswith("law(") for d in continuous["drives"])
    # the catalog units are heavier than the law's at the continuous optimum, so the moving mass grows
    assert out["objective_N"] > continuous["objective_N"]


@pytest.mark.slow
def test_the_spatial_problem_with_drive_design_variables_passes_check_totals():
    """Minutes on a fresh machine (the spatial kernels compile): the SCARA with its drives sized, exact
    derivatives in the diameters, finite differences in the drive sizes."""
    case = fa.load_case(SCARA, DRIVES + ['design.objective="moving-mass"', "simulation.n_time_points=41"])
    prob = fa.build_problem(case, "ks", derivatives="exact")
    prob.run_model()
    data = prob.check_totals(method="fd", form="central", step=1e-6, step_calc="rel_element", out_stream=None)
    assert ("drive_aggregate.KS", "design.T_drive") in data
    assert_check_totals(data, atol=1e-6, rtol=1e-4)


@pytest.mark.slow       # about a minute: the three-task duty cycle optimised with its drives sized
def test_every_task_simulates_the_sized_drives_and_meets_their_limits_on_the_fine_grid():
    """Issue 23's drive consistency in every task: at the optimum of the multi-task case every task's simulation
    carries the sized elbow drive's mass and every task's limits its rotor inertia (to 1e-9), and every drive
    limit holds on the fine grid of every task."""
    case = fa.load_case("cases/two_link_pick_and_place.toml", DRIVES + ['design.objective="moving-mass"',
                                                                       "simulation.n_time_points=51"])
    prob = fa.build_problem(case, "ks-adaptive", derivatives="exact")
    result = fa.run_problem(prob)
    assert result.success, result.message
    T = prob.get_val("design.T_drive", units="N*m")
    D = prob.get_val("design.D", units="m")
    mass, J = _law(case, "mass_kg", T), _law(case, "rotor_inertia_kg_m2", T)
    names = prob.model.task_names
    assert len(names) == 3
    for k, name in enumerate(names):
        task = getattr(prob.model.tasks, name)
        arm = task.simulation._sized_case().arm(D)
        assert abs(arm.links[0].tip_mass_kg - mass[1]) <= 1e-9                 # drive 2 at link 1's tip
        assert arm.links[1].tip_mass_kg == case.for_task(k).arm(D).links[1].tip_mass_kg     # end effector + payload
        assert np.allclose(task.drive_limits.get_val("rotor_inertia"), J, rtol=0, atol=1e-9)
    _limits_hold_on_the_fine_grid(case, T, D)
    assert [d["mass_kg"] for d in result.drives] == pytest.approx(mass, abs=1e-9)


def test_drives_fixed_at_todays_tip_mass_change_nothing_in_the_spatial_kind(tmp_path):
    """The SCARA with its 2 kg elbow mass a fixed 2 kg catalog unit: the spatial simulation is today's, bit for bit."""
    path = _catalog(tmp_path, (("base", 50.0, 100.0, 3.0), ("elbow", 5.0, 10.0, 2.0)))
    short = ["simulation.n_time_points=11", "simulation.max_step_s=5e-4", 'links.*.basis="clamped-free"']
    case = fa.load_case(SCARA, short)
    fixed = fa.load_case(SCARA, short + [f'drives.catalog="{path}"', 'drives.mode="fixed"',
                                         'drives.units=["base", "elbow"]'])
    assert fixed.tip_masses_kg == case.tip_masses_kg == (2.0, 1.0)
    a, b = case.simulate(), fixed.simulate()
    assert np.array_equal(a.torques_Nm, b.torques_Nm) and np.array_equal(a.stress_Pa, b.stress_Pa)
    assert np.array_equal(a.deviation_m, b.deviation_m)


@pytest.mark.slow       # two optimisations of the paper's case on a short grid
def test_drives_fixed_at_todays_tip_masses_leave_todays_optimum_unchanged(tmp_path):
    """Issue 23: with the drives fixed at today's tip masses (a 2 kg elbow unit, ratings far above what the move
    asks) and buckling and fatigue off (the paper's case), the optimum is today's: weight, diameters, iterations."""
    path = _catalog(tmp_path, (("base", 1000.0, 1e4, 3.0), ("elbow", 500.0, 1e4, 2.0)))
    grid = ["simulation.n_time_points=41"]
    today = fa.load_case(CASE, grid)
    fixed = fa.load_case(CASE, grid + [f'drives.catalog="{path}"', 'drives.mode="fixed"',
                                       'drives.units=["base", "elbow"]'])
    assert not fixed.constraints.local_buckling and fixed.constraints.fatigue_life_h == 0
    a = fa.run_problem(fa.build_problem(today, "ks-adaptive"))
    b = fa.run_problem(fa.build_problem(fixed, "ks-adaptive"))
    assert a.success and b.success and b.objective == "link-weight"
    assert b.iterations == a.iterations and b.model_evaluations == a.model_evaluations
    assert b.weight_N == pytest.approx(a.weight_N, rel=1e-12)
    np.testing.assert_allclose(b.diameters_mm, a.diameters_mm, rtol=1e-10)


def test_a_catalog_units_torsional_stiffness_makes_its_joint_flexible(tmp_path):
    """A unit whose datasheet gives a torsional stiffness (issue 24: "their stiffness and inertia come from the
    catalog"): the joint it drives is flexible at that stiffness, the same response as the link's own
    ``joint_stiffness_Nm_rad`` with a catalog that gives none; a stiffness on the link wins over the unit's."""
    k = 3.0e4
    rigid = _catalog(tmp_path)
    stiff = tmp_path / "stiff.toml"
    stiff.write_text(rigid.read_text().replace("source = \"test\"", f"torsional_stiffness_Nm_rad = {k}\nsource = \"test\""))
    short = ["simulation.n_time_points=31", 'drives.mode="fixed"', 'drives.units=["B", "A"]']
    from_catalog = fa.load_case(CASE, short + [f'drives.catalog="{stiff}"'])
    from_links = fa.load_case(CASE, short + [f'drives.catalog="{rigid}"', f"links.*.joint_stiffness_Nm_rad={k}"])
    plain = fa.load_case(CASE, short + [f'drives.catalog="{rigid}"'])
    assert [j.stiffness_Nm_rad for j in from_catalog.arm().joints] == [k, k]
    assert plain.arm().joints == ()
    a, b, c = from_catalog.simulate(), from_links.simulate(), plain.simulate()
    np.testing.assert_array_equal(a.deviation_m, b.deviation_m)
    np.testing.assert_array_equal(a.torques_Nm, b.torques_Nm)
    assert a.max_deviation_m > 1.05 * c.max_deviation_m         # the drives' compliance shows in the deviation
    softer = fa.load_case(CASE, short + [f'drives.catalog="{stiff}"', f"links.*.joint_stiffness_Nm_rad={k / 2}"])
    assert [j.stiffness_Nm_rad for j in softer.arm().joints] == [k / 2, k / 2]


def test_a_catalog_that_stiffens_some_joints_only_is_refused_in_one_line(tmp_path):
    """Flexible and rigid joints are not mixed (as with the links' own key): a unit with a stiffness beside one
    without is a one-line error naming the joint and the key that would settle it."""
    text = _catalog(tmp_path).read_text()
    first = text.index('source = "test"')
    path = tmp_path / "half.toml"
    path.write_text(text[:first] + 'torsional_stiffness_Nm_rad = 3e4\n' + text[first:])     # unit A only
    with pytest.raises(CaseError) as err:
        fa.load_case(CASE, ['drives.mode="fixed"', 'drives.units=["A", "B"]', f'drives.catalog="{path}"'])
    message = str(err.value)
    assert "drives: expected a torsional stiffness for every joint or for none" in message
    assert "joint 2 (B; give links.2.joint_stiffness_Nm_rad)" in message and "\n" not in message
