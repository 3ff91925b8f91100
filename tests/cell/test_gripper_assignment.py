"""Gripper assignment: options, grips on material, poses against an analytic flattening, reasons."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from shapely.geometry import Point, Polygon

from factories.cells import LEAD, NCF, OPEN_UD, RADIUS, default_motion, l_shape, make_plies, rectangle
from pipeline.cell.assign import assign, footprint
from pipeline.cell.model import DEFAULT_CELL, load_cell
from pipeline.cell.robot import RobotKinematics


@pytest.fixture(scope="module")
def cell():
    return load_cell()


@pytest.fixture(scope="module")
def kins(cell):
    return {r.name: RobotKinematics(cell, r.name) for r in cell.spec.robots}


@pytest.fixture(scope="module")
def sample(cell, kins):
    """A strip off the centre line (one robot), a big sheet (a team), an L that one gripper takes
    off-centre, a big L (a team)."""
    shapes = [
        rectangle(250, 1200, centre=(-300, 900)),
        rectangle(1600, 2000),
        l_shape(280, 1400, 140, 700),
        l_shape(1300, 1500, 550, 600, centre=(-100, 1100)),
    ]
    plies = make_plies(shapes)
    return plies, assign(plies, cell, kinematics=kins)


def grips(result):
    for ply in result.plies:
        for option in ply.options:
            for grip in option.grips:
                yield ply, option, grip


def test_every_ply_gets_options_of_the_right_kind(sample):
    _, result = sample
    assert not result.infeasible
    ids = {p.name: [o.id for o in p.options] for p in result.plies}
    # the strip lies on rob2's side of the mold's centre line: rob1 is not offered it alone
    assert ids["P1"] == ["rob2"]
    (skipped,) = next(p for p in result.plies if p.name == "P1").dropped
    assert skipped.startswith("rob1: not offered alone") and "far side" in skipped
    assert ids["P2"] == ["rob1+rob2"]
    # the narrow L that one bar takes leaves its leg's corner beyond the size rule: each robot's second
    # bar holds it, and the bar alone stays beside it
    assert ids["P3"] == ["rob1:second", "rob1", "rob2:second", "rob2"]
    # the big L's leg: two bars leave it folding, a second bar on one robot holds it
    assert ids["P4"] == ["rob1+rob2:second", "rob1+rob2"]


def analytic_form(ply_index: int, points_2d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Exact form points (k, 3) and inward normals (k, 3), part frame, of flat points (k, 2)."""
    sx = default_motion(ply_index).inverse(points_2d)
    phi = sx[:, 0] / RADIUS
    points = np.column_stack([sx[:, 1], -RADIUS * np.sin(phi), -RADIUS * np.cos(phi)])
    normals = np.column_stack([np.zeros(len(phi)), np.sin(phi), np.cos(phi)])
    return points, normals


def test_drop_points_and_poses_match_the_analytic_flattening(sample):
    plies, result = sample
    X_CP = result.mold.X_CP
    R_CP = X_CP[:3, :3]
    for ply, option, grip in grips(result):
        index = plies.plies[[p.name for p in plies.plies].index(ply.name)].index
        exact, normal = analytic_form(index, np.array([grip.grip_point_2d]))
        assert np.linalg.norm(np.asarray(grip.drop_point_3d) - exact[0]) <= 1.0
        drop_R = np.asarray(grip.drop_tcp.rotation)
        # TCP z into the material, against the surface normal
        assert np.degrees(np.arccos(np.clip(-drop_R[:, 2] @ (R_CP @ normal[0]), -1, 1))) < 0.5
        # x along the flat grip axis mapped into the form
        motion = default_motion(index)
        d_sx = motion.R.T @ np.asarray(grip.grip_axis_2d)
        phi = default_motion(index).inverse(np.array([grip.grip_point_2d]))[0, 0] / RADIUS
        tangent = d_sx[0] * np.array([0.0, -np.cos(phi), np.sin(phi)]) + d_sx[1] * np.array([1.0, 0.0, 0.0])
        tangent = R_CP @ (tangent / np.linalg.norm(tangent))
        assert np.degrees(np.arccos(np.clip(drop_R[:, 0] @ tangent, -1, 1))) < 1.0
        # the drop TCP sits on the fabric's top face above the drop point
        top = R_CP @ exact[0] + X_CP[:3, 3] + NCF.thickness_mm * (R_CP @ normal[0])
        assert np.linalg.norm(np.asarray(grip.drop_tcp.position) - top) <= 1.0


def test_rotations_are_proper_and_the_stored_joints_reach_them(sample, kins):
    _, result = sample
    for ply, option, grip in grips(result):
        for pose, joints in ((grip.pick_tcp, grip.pick_joints), (grip.drop_tcp, grip.drop_joints)):
            R = np.asarray(pose.rotation)
            assert np.allclose(R.T @ R, np.eye(3), atol=1e-9) and np.isclose(np.linalg.det(R), 1.0)
            X = kins[grip.robot].fk(joints)
            assert np.linalg.norm(X[:3, 3] * 1000 - np.asarray(pose.position)) <= 0.1
            assert np.allclose(X[:3, :3], R, atol=2e-3)
        assert np.allclose(np.asarray(grip.pick_tcp.rotation)[:, 2], [0, 0, -1], atol=1e-9)


def test_table_placement_lays_the_mold_axis_along_x_centred_on_the_spot(sample, cell):
    plies, result = sample
    for ply, record in zip(plies.plies, result.plies):
        a = np.radians(record.table.angle_deg)
        R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        axis_flat = default_motion(ply.index).R @ np.array([0.0, 1.0])  # the developable x (the axis)
        assert abs((R @ axis_flat)[0]) > 0.9999
        centre = R @ np.asarray(ply.min_rect_2d.center) + np.asarray(record.table.offset[:2])
        assert np.allclose(centre, cell.spec.table.spot, atol=1e-6)
        assert record.table.offset[2] == cell.spec.table.top_z


def test_a_ply_reaching_over_the_table_edge_from_the_spot_is_moved_in_where_it_fits(cell):
    # a 2000 × 1600 mm sheet on a 2100 × 1700 mm table whose spot lies 200 mm and 100 mm off its
    # centre: laid on the spot it would reach 150 mm and 50 mm over two edges; it fits, so it is
    # moved in just that far. On a table shorter than the sheet it stays on the spot along the
    # table's length, and is refused with its size.
    from pipeline.cell.form import PlyForm, table_fault, table_placement
    from pipeline.cell.mold import place_mold

    plies = make_plies([rectangle(1600, 2000)])
    form = PlyForm(plies.plies[0], place_mold(plies, cell.spec.mold))
    centre = np.asarray(cell.spec.table.center, float)
    table = cell.spec.table.model_copy(update={"size": [2100.0, 1700.0], "spot": list(centre + [200.0, 100.0])})
    placement = table_placement(form, table, form.mold_axis_2d())
    laid = placement.laid_mm(form.ply.contour_2d)[:, :2]
    assert table_fault(form, table, placement) is None
    np.testing.assert_allclose(laid.max(axis=0), centre + [1050.0, 850.0], atol=1e-6)   # at the edges, no further
    np.testing.assert_allclose(laid.min(axis=0), centre + [-950.0, -750.0], atol=1e-6)
    short = table.model_copy(update={"size": [1900.0, 1700.0]})
    at_spot = table_placement(form, short, form.mold_axis_2d())
    centre_laid = np.asarray(at_spot.laid_mm([form.ply.min_rect_2d.center])[0, :2])
    assert centre_laid[0] == pytest.approx(short.spot[0], abs=1e-6)
    assert table_fault(form, short, at_spot) == \
        "its flat pattern, laid with the mold axis along x, takes 2000 × 1600 mm: more than the 1900 × 1700 mm table"


def test_pick_tcps_lie_on_the_flat_pattern_as_laid_on_the_table(sample):
    plies, result = sample
    for ply, record in zip(plies.plies, result.plies):
        X_CF = record.table.X_CF_mm()
        for option in record.options:
            for grip in option.grips:
                laid = record.table.laid_mm(grip.grip_point_2d)[0]
                assert np.allclose(grip.pick_tcp.position, laid + [0.0, 0.0, NCF.thickness_mm], atol=1e-9)
                axis_C = X_CF[:3, :2] @ np.asarray(grip.grip_axis_2d)
                assert np.allclose(np.asarray(grip.pick_tcp.rotation)[:, 0], axis_C / np.linalg.norm(axis_C), atol=1e-9)


def test_team_holds_the_rims_along_the_axis_each_robot_on_its_side(sample, cell):
    _, result = sample
    option = result.plies[1].options[0]
    by_robot = {g.robot: g for g in option.grips}
    assert by_robot["rob1"].drop_tcp.position[1] < 0 < by_robot["rob2"].drop_tcp.position[1]
    for grip in option.grips:
        assert abs(np.asarray(grip.drop_tcp.rotation)[0, 0]) > 0.999  # gripper along the mold axis (cell x)
    span = 1600.0
    assert option.spacing_mm == pytest.approx((1 - 2 * cell.spec.assign.rim_inset) * span, rel=0.01)


def test_grips_of_l_shapes_lie_on_material(sample, cell):
    plies, result = sample
    for k in (2, 3):
        ply = plies.plies[k]
        polygon = Polygon(ply.contour_2d)
        for option in result.plies[k].options:
            for grip in option.grips:
                centre, axis = np.asarray(grip.grip_point_2d), np.asarray(grip.grip_axis_2d)
                assert polygon.contains(Point(centre))
                g = cell.gripper(grip.gripper)
                foot = footprint(centre, axis, g.length_mm, g.width_mm)
                # the footprint between the first and last point along it where it meets the ply
                held = foot.intersection(polygon)
                t = [(np.asarray(xy) - centre) @ axis for xy in np.asarray(held.exterior.coords)]
                coverage = held.area / (g.width_mm * (max(t) - min(t)))
                assert coverage >= cell.spec.assign.min_coverage - 1e-6
    # the small L: the rectangle's centre is on the notch's corner; the gripper moved off it
    grip = result.plies[2].options[0].grips[0]
    assert np.linalg.norm(np.asarray(grip.grip_point_2d) - np.asarray(plies.plies[2].min_rect_2d.center)) > 20


def reason_of(plies, cell, kins=None):
    result = assign(plies, cell, kinematics=kins)
    assert len(result.infeasible) == 1
    return result.infeasible[0].infeasible_reason


def test_doubly_curved_ply_is_infeasible(cell, kins):
    reason = reason_of(make_plies([rectangle(300, 1000)], curvature_of={0: "double"}), cell, kins)
    assert "doubly curved" in reason


def test_air_permeable_ply_names_the_library_gripper_to_mount(cell, kins):
    plies = make_plies([rectangle(300, 1000)], materials=(OPEN_UD,))
    reason = reason_of(plies, cell, kins)
    assert "air-permeable" in reason and "vacuum" in reason
    assert "the library's volume-flow snake VF-1800 could; mount it in the cell" in reason


def test_air_permeable_ply_is_taken_once_the_volume_flow_snake_is_mounted(tmp_path, cell):
    data = yaml.safe_load(DEFAULT_CELL.read_text())
    for robot in data["robots"]:
        robot["grippers"] = ["SV-1800", "VF-1800"]
    path = write_cell(tmp_path, data)
    result = assign(make_plies([rectangle(300, 1000)], materials=(OPEN_UD,)), load_cell(path))
    assert not result.infeasible
    assert {g.gripper for _, _, g in grips(result)} == {"VF-1800"}


def test_too_large_for_any_team(cell, kins):
    reason = reason_of(make_plies([rectangle(1600, 2700)]), cell, kins)
    assert "too large" in reason and "2700 mm along SV-2400" in reason
    assert "2 × 90 mm overhang (NCF-300: 2 × its bending length 45 mm)" in reason


def test_too_heavy_for_any_team(cell, kins):
    reason = reason_of(make_plies([rectangle(1400, 2000)], materials=(LEAD,)), cell, kins)
    assert "too heavy" in reason and "as a team" in reason


def write_cell(folder: Path, data: dict) -> Path:
    """A cell file in ``folder`` whose URDF and gripper library are the bundled ones."""
    data = dict(data)
    data["gripper_library"] = str(DEFAULT_CELL.parent / data["gripper_library"])
    data["robots"] = [dict(r, urdf=str(DEFAULT_CELL.parent / r["urdf"])) for r in data["robots"]]
    path = folder / "cell.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_unreachable_mold_drops_every_option_with_its_reason(tmp_path):
    data = yaml.safe_load(DEFAULT_CELL.read_text())
    data["mold"]["center"] = [5200, 0, 3800]  # out of the robots' reach
    cell = load_cell(write_cell(tmp_path, data))
    result = assign(make_plies([rectangle(300, 1000)]), cell)
    (ply,) = result.infeasible
    assert ply.infeasible_reason.startswith("no reachable option")
    # each robot alone, then the team tried as the fallback
    assert [d.split(":")[0] for d in ply.dropped] == ["rob1", "rob2", "rob1+rob2"]
    assert all("cannot reach the drop" in d for d in ply.dropped)


def test_flat_tool_plies_are_assigned_too(cell, kins):
    result = assign(make_plies([rectangle(250, 1000), rectangle(900, 1400)], tool="plane"), cell, kinematics=kins)
    assert not result.infeasible
    # the team's layout, and one robot's two bars on both rims as its spare
    assert [o.id for o in result.plies[1].options] == ["rob1+rob2", "rob1:spare+second", "rob2:spare+second"]


def test_a_ply_with_no_room_for_a_footprint_on_material_is_refused(cell, kins):
    # a U of two 50 mm legs joined at one end: a 120 mm wide gripper finds at most ~40 % on material
    u = Polygon([(-200, 300), (200, 300), (200, 1700), (150, 1700), (150, 400), (-150, 400), (-150, 1700), (-200, 1700)])
    reason = reason_of(make_plies([u]), cell, kins)
    assert "no place for SV-2400 on material" in reason


def test_a_mirrored_flat_pattern_is_refused(cell, kins):
    plies = make_plies([rectangle(300, 1000)])
    ply = plies.plies[0]
    flip = np.array([1.0, -1.0])
    mirrored = ply.model_copy(update={
        "contour_2d": (np.asarray(ply.contour_2d) * flip).tolist(),
        "mesh": ply.mesh.model_copy(update={"nodes_2d": (np.asarray(ply.mesh.nodes_2d) * flip).tolist()}),
        "min_rect_2d": ply.min_rect_2d.model_copy(update={
            "center": (np.asarray(ply.min_rect_2d.center) * flip).tolist(), "angle_deg": -ply.min_rect_2d.angle_deg}),
    })
    plies = plies.model_copy(update={"plies": [mirrored]})
    assert "mirrored" in reason_of(plies, cell, kins)


def test_a_single_robot_ply_out_of_both_robots_reach_alone_falls_back_to_a_team(tmp_path):
    # rails 2.70 m off the centre line: a strip in the middle is out of reach of either robot alone,
    # but a team holds it at its rims, 90 mm closer to each robot
    data = yaml.safe_load(DEFAULT_CELL.read_text())
    data["robots"][0]["base"]["position"] = [0, -2700, 0]
    data["robots"][1]["base"]["position"] = [0, 2700, 0]
    cell = load_cell(write_cell(tmp_path, data))
    result = assign(make_plies([rectangle(300, 1200)]), cell)
    (ply,) = result.plies
    assert [o.id for o in ply.options] == ["rob1+rob2"]
    assert {d.split(":")[0] for d in ply.dropped} == {"rob1", "rob2"}


# --------------------------------------------------------------------------- the gripper choice


def test_the_large_sheets_of_the_sample_need_the_2400_mm_bar(tmp_path, cell, kins):
    # the sample's largest ply, 2.2 × 1.7 m of NCF-300 (c = 45 mm): an 1800 mm bar leaves 200 mm
    # beyond each end, more than 2c; the default cell's 2400 mm bars hold it as a team
    big = make_plies([rectangle(1700, 2200)])
    (ply,) = assign(big, cell, kinematics=kins).plies
    assert [o.id for o in ply.options] == ["rob1+rob2"]
    assert {g.gripper for g in ply.options[0].grips} == {"SV-2400"}
    data = yaml.safe_load(DEFAULT_CELL.read_text())
    for robot in data["robots"]:
        robot["grippers"] = ["SV-1800"]
    short = load_cell(write_cell(tmp_path, data))
    reason = reason_of(big, short)
    assert "2200 mm along SV-1800, more than its 1800 mm + 2 × 90 mm overhang" in reason
    assert "the library's vacuum snake SV-2400 could; mount it in the cell" in reason


def test_each_robot_takes_the_first_mounted_gripper_that_fits(tmp_path):
    data = yaml.safe_load(DEFAULT_CELL.read_text())
    for robot in data["robots"]:
        robot["grippers"] = ["SV-1800", "SV-2400"]
    result = assign(make_plies([rectangle(250, 1200, centre=(0, 1000)), rectangle(1700, 2200)]),
                    load_cell(write_cell(tmp_path, data)))
    strip, sheet = result.plies
    assert {g.gripper for o in strip.options for g in o.grips} == {"SV-1800"}
    assert {g.gripper for o in sheet.options for g in o.grips} == {"SV-2400"}


# --------------------------------------------------------------------------- single robots by side


def test_a_strip_on_the_centre_line_is_offered_to_both_robots(cell, kins):
    (ply,) = assign(make_plies([rectangle(250, 1200, centre=(0, 1000))]), cell, kinematics=kins).plies
    assert [o.id for o in ply.options] == ["rob1", "rob2"]
    assert ply.dropped == []


def test_strips_on_either_side_go_to_the_robot_on_that_side(cell, kins):
    plies = make_plies([rectangle(250, 1200, centre=(-300, 900)), rectangle(250, 1200, centre=(300, 900))])
    result = assign(plies, cell, kinematics=kins)
    sides = {}
    for ply in result.plies:
        (option,) = ply.options
        (grip,) = option.grips
        sides[option.id] = np.sign(grip.drop_tcp.position[1] - cell.spec.mold.center[1])
    rail = {r.name: np.sign(r.base.position[1]) for r in cell.spec.robots}
    assert set(sides) == {"rob1", "rob2"}
    assert all(sides[r] == rail[r] for r in sides)


def test_the_far_robot_takes_a_strip_the_near_one_cannot_reach(tmp_path, cell, kins):
    plies = make_plies([rectangle(250, 1200, centre=(-300, 900)), rectangle(250, 1200, centre=(300, 900))])
    (option,) = assign(plies, cell, kinematics=kins).plies[0].options
    data = yaml.safe_load(DEFAULT_CELL.read_text())
    index = [r["name"] for r in data["robots"]].index(option.id)
    data["robots"][index]["base"]["position"][1] *= 3  # its rail moved out of reach of the mold
    ply = assign(plies, load_cell(write_cell(tmp_path, data))).plies[0]
    other = data["robots"][1 - index]["name"]
    assert [o.id for o in ply.options] == [other]
    assert any(d.startswith(f"{option.id}: {option.id} cannot reach") for d in ply.dropped)


def test_a_robot_over_the_centre_line_is_near_every_ply():
    cell = load_cell(DEFAULT_CELL.parent / "three_robot.yaml")
    plies = make_plies([rectangle(250, 1200, centre=(-300, 900)), rectangle(250, 1200, centre=(300, 900))])
    result = assign(plies, cell)
    assert not result.infeasible
    for ply in result.plies:
        ids = [o.id for o in ply.options]
        assert "rob3" in ids and len(ids) == 2


def test_team_bars_follow_the_slanted_rims_of_a_trapezoid(cell, kins):
    # 1500 across, 1900 along, the rims leaning 6° and 10°: bars along the rectangle's sides would
    # leave its wide end's corners ~200 mm beyond them (more than 2c = 90 mm); along the rims, none
    trapezoid = Polygon([(-750, 0), (750, 0), (750 - 1900 * np.tan(np.radians(10)), 1900),
                         (-750 + 1900 * np.tan(np.radians(6)), 1900)])
    plies = make_plies([trapezoid])
    (ply,) = assign(plies, cell, kinematics=kins).plies
    (option,) = ply.options
    corners = default_motion(0).forward(np.asarray(trapezoid.exterior.coords)[:-1])  # flat-pattern corners
    reach = []
    for corner in corners:
        nearest = np.inf
        for grip in option.grips:
            c, a = np.asarray(grip.grip_point_2d), np.asarray(grip.grip_axis_2d)
            half = 0.5 * cell.gripper(grip.gripper).length_mm
            d = corner - c
            t = np.clip(d @ a, -half, half)
            nearest = min(nearest, float(np.linalg.norm(d - t * a)))
        reach.append(nearest)
    # every corner lies within the rim inset of a bar (its rim runs along the bar)
    assert max(reach) <= cell.spec.assign.rim_inset * 1500 + 5
    axes = [np.asarray(g.grip_axis_2d) for g in option.grips]
    lean = np.degrees(np.arccos(min(1.0, abs(float(axes[0] @ axes[1])))))
    assert lean == pytest.approx(16.0, abs=1.0)


def test_the_longest_unheld_flap_is_measured(sample, cell):
    _, result = sample
    c = 45.1  # NCF-300 of the factories
    flaps = {p.name: [o.unheld_flap_mm for o in p.options] for p in result.plies}
    # the strip and the sheet: only the rims beside the bars are unheld, within 2c
    assert all(f <= 2 * c for f in flaps["P1"] + flaps["P2"])
    # the big L (1300 × 1500, notch 550 × 600): its leg hangs far beyond what two rim bars hold, and a
    # second bar on one robot holds it within 2c
    second, two_bars = flaps["P4"]
    assert two_bars > 3.5 * c and second <= 2 * c


def test_a_team_across_a_tapering_strip_holds_it_at_its_ends(cell, kins):
    """A strip 2000 mm long, 380 mm wide at one end and 260 mm at the other, its bars across it at
    the ends (the layout of rims across the axis): each bar stays at its end, where its footprint
    is on material, rather than moving in to where the strip is wider: a bar 300 mm in leaves a
    300 mm flap beyond it, which folds when laid."""
    from pipeline.cell.candidates import team_candidate
    from pipeline.cell.form import PlyForm
    from pipeline.cell.mold import place_mold

    strip = Polygon([(-190, 0), (190, 0), (130, 2000), (-130, 2000)])
    plies = make_plies([strip], tool="plane")
    form = PlyForm(plies.plies[0], place_mold(plies, cell.spec.mold))
    g = cell.gripper("SV-2400")
    team = team_candidate(form, ("rob1", "rob2"), (g, g), plies.material(plies.plies[0].material), cell,
                          form.mold_axis_2d(), kins, across=True)
    ends = default_motion(0).forward(np.array([[0.0, 0.0], [0.0, 2000.0]]))
    flaps = sorted(float(np.min(np.linalg.norm(ends - np.asarray(c), axis=1))) for c in team.centres)
    inset = cell.spec.assign.rim_inset * 2000
    assert flaps == pytest.approx([inset, inset], abs=30.0)


def test_a_team_s_bar_across_a_long_strip_of_a_light_fabric_leaves_no_more_flap_beyond_it_than_the_size_rule(cell, kins):
    """rim_inset × a 2400 mm span puts a bar's centre line 180 mm in from the strip's end: with a
    fabric of bending length 23 mm that leaves a 120 mm flap (5 bending lengths) beyond the bar,
    which folds when laid. The bar comes out to the overhang the size rule allows beyond a
    gripper's ends (2 bending lengths); on a 1600 mm strip of NCF (c = 45 mm) the plain inset
    leaves less than that, and stays."""
    from pipeline.cell.candidates import team_candidate
    from pipeline.cell.form import PlyForm
    from pipeline.cell.grippers import allowed_overhang_mm
    from pipeline.cell.mold import place_mold

    light = NCF.model_copy(update={"name": "LIGHT", "bending_rigidity_Nm": NCF.bending_rigidity_Nm / 8})
    g = cell.gripper("SV-2400")
    inset = cell.spec.assign.rim_inset
    allowed = allowed_overhang_mm(light, cell.spec.assign)
    assert allowed < inset * 2400 - 0.5 * g.width_mm
    for material, length, beyond in ((light, 2400.0, allowed), (NCF, 1600.0, inset * 1600 - 0.5 * g.width_mm)):
        plies = make_plies([Polygon([(-150, 0), (150, 0), (150, length), (-150, length)])], tool="plane",
                           materials=(material,))
        form = PlyForm(plies.plies[0], place_mold(plies, cell.spec.mold))
        team = team_candidate(form, ("rob1", "rob2"), (g, g), material, cell, form.mold_axis_2d(), kins, across=True)
        ends = default_motion(0).forward(np.array([[0.0, 0.0], [0.0, length]]))
        flaps = sorted(float(np.min(np.linalg.norm(ends - np.asarray(c), axis=1))) - 0.5 * g.width_mm
                       for c in team.centres)
        assert flaps == pytest.approx([beyond, beyond], abs=5.0), material.name


def test_a_team_on_the_close_rims_of_a_stepped_strip_staggers_its_bars_though_a_centre_lies_beside_the_material(cell, kins):
    """A strip 2200 mm long and 480 mm wide whose one long rim steps in by 200 mm 900 mm along it
    (that end 480 mm wide, the rest 280 mm): the bar on the stepped rim holds the wide end's rim,
    its centre beside the material wherever the bar may lie along it. The rims are closer than
    ``min_team_spacing_mm``, so the bars are staggered along them (the wrists above the two
    centres would meet), each holding as much of the ply as before."""
    from shapely import Point

    from pipeline.cell.candidates import team_candidate
    from pipeline.cell.form import PlyForm
    from pipeline.cell.mold import place_mold

    stepped = Polygon([(0, 0), (900, 0), (900, 200), (2200, 200), (2200, 480), (0, 480)])
    plies = make_plies([stepped], tool="plane")
    form = PlyForm(plies.plies[0], place_mold(plies, cell.spec.mold))
    g = cell.gripper("SV-2400")
    team = team_candidate(form, ("rob1", "rob2"), (g, g), plies.material(plies.plies[0].material), cell,
                          form.mold_axis_2d(), kins)
    centres, axes = [np.asarray(c) for c in team.centres], [np.asarray(a) for a in team.axes]
    assert not all(form.polygon.contains(Point(*c)) for c in centres)
    gap = centres[1] - centres[0]
    along = abs(float(gap @ axes[0]))
    assert along > 100.0     # staggered: the shift is capped by half of how much longer the bar is than the rim
    for c, a, unmoved in zip(centres, axes, (1.0, -1.0)):
        held = footprint(c, a, g.length_mm, g.width_mm).intersection(form.polygon).area
        back = footprint(c + unmoved * 0.5 * along * a * np.sign(gap @ axes[0]), a, g.length_mm, g.width_mm)
        assert held >= 0.99 * back.intersection(form.polygon).area
