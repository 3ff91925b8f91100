"""A robot's second bar: the third grip of a ply that two bars leave a folding flap of, and one robot's
two bars on a ply a team cannot take."""

import numpy as np
import pytest
import shapely

from factories.cells import NCF, l_shape, make_plies, rectangle, without_second_bars
from pipeline.cell.assign import assign
from pipeline.cell.candidates import SECOND_SPARE_LAYOUT
from pipeline.cell.grippers import allowed_overhang_mm, folding_flap_mm
from pipeline.cell.model import Cell, load_cell
from pipeline.cell.motion import held_bars, hang_m
from pipeline.errors import BadInput
from pipeline.physics.grasps import rehearse_option


@pytest.fixture(scope="module")
def cell():
    return load_cell()


def with_second_bar_spec(cell: Cell, **fields) -> Cell:
    robots = [r.model_copy(update={"second_bar": r.second_bar.model_copy(update=fields)}) for r in cell.spec.robots]
    return Cell(cell.path, cell.spec.model_copy(update={"robots": robots}), cell.library)


@pytest.fixture(scope="module")
def l_ply(cell):
    plies = make_plies([l_shape(1600, 1600, 800, 800)], tool="plane")
    return plies, assign(plies, cell, rehearse=rehearse_option)


def test_an_l_s_leg_is_held_by_one_robot_s_second_bar_and_laid_without_a_fold(cell, l_ply):
    plies, result = l_ply
    (ply,) = result.plies
    first = ply.options[0]
    assert first.id.endswith("second") and "a second bar on" in first.layout
    # two bars leave the leg unheld beyond the fold limit; the second bar holds it within the size rule
    two_bars = [o for o in ply.options if not any(g.second_bar for g in o.grips)]
    assert two_bars and all(o.unheld_flap_mm > folding_flap_mm(NCF, cell.spec.assign) for o in two_bars)
    assert first.unheld_flap_mm <= allowed_overhang_mm(NCF, cell.spec.assign)
    assert result.warnings == []
    # the coarse cloth folds the two-bar layouts and lays the one with the second bar
    assert first.rehearsal.folded_triangles == 0 and first.rehearsal.placement_mean_mm < 1.0
    assert all(o.rehearsal.folded_triangles > 2 for o in two_bars)


def test_the_second_bar_lies_on_the_ply_within_the_slide_s_reach(cell, l_ply):
    plies, result = l_ply
    (ply,) = result.plies
    (holder,) = [g for g in ply.options[0].grips if g.second_bar is not None]
    second = holder.second_bar
    spec = cell.robot(holder.robot).second_bar
    a = np.asarray(holder.grip_axis_2d)
    offset_2d = np.asarray(second.grip_point_2d) - np.asarray(holder.grip_point_2d)
    across = abs(float(offset_2d @ np.array([-a[1], a[0]])))
    assert spec.reach_mm[0] <= across <= spec.reach_mm[1]
    assert shapely.Polygon(plies.plies[0].contour_2d).contains(shapely.Point(*second.grip_point_2d))
    # on the table the slide holds it in the TCP's plane, as far from the TCP as on the flat ply
    assert abs(second.offset_tcp_mm[2]) < 1e-6
    assert np.linalg.norm(second.offset_tcp_mm) == pytest.approx(np.linalg.norm(offset_2d), abs=1e-6)
    # its drop point is the same material point in the form (the plane: flat (s, x) -> (x, -s, 0))
    nodes_2d, nodes_3d = np.asarray(plies.plies[0].mesh.nodes_2d), np.asarray(plies.plies[0].mesh.nodes_3d)
    nearest = np.argmin(np.linalg.norm(nodes_2d - second.grip_point_2d, axis=1))
    moved = np.linalg.norm(nodes_2d[nearest] - second.grip_point_2d)
    assert np.linalg.norm(nodes_3d[nearest] - second.drop_point_3d) == pytest.approx(moved, abs=1.0)
    # what hangs below the grips counts the second bar
    grips = ply.options[0].grips
    two = hang_m(nodes_2d, [(g.grip_point_2d, g.grip_axis_2d, 2400.0) for g in grips])
    assert hang_m(nodes_2d, held_bars(grips, cell)) < two
    assert cell.holding_force_N(holder) == cell.gripper(holder.gripper).holding_force_N + \
        cell.gripper(second.gripper).holding_force_N


def test_a_rectangle_gets_no_second_bar(cell):
    (ply,) = assign(make_plies([rectangle(1400, 1800)], tool="plane"), cell, rehearse=rehearse_option).plies
    assert ply.options and not any(g.second_bar for o in ply.options for g in o.grips)


def test_a_second_bar_that_cannot_reach_the_form_within_its_stroke_is_dropped_with_the_reason(cell):
    # on the concave cylinder (R 2.2 m) a second bar 600-800 mm beside its first must rise tens of mm
    stiff = with_second_bar_spec(cell, stroke_mm=2.0)
    (ply,) = assign(make_plies([l_shape(1600, 1600, 800, 800)]), stiff).plies
    assert not any(g.second_bar for o in ply.options for g in o.grips)
    assert any("more than its 2 mm stroke" in d for d in ply.dropped), ply.dropped
    (curved,) = assign(make_plies([l_shape(1600, 1600, 800, 800)]), cell).plies
    assert any(g.second_bar for g in curved.options[0].grips)


def test_one_robot_s_two_bars_are_the_spare_of_a_ply_too_wide_for_one_bar(cell):
    # 418 mm across: wider than one bar takes with 3c beside it (120 + 6 × 45 mm), so only a team takes it
    plies = make_plies([rectangle(418, 447)], tool="plane")
    (ply,) = assign(plies, cell, rehearse=rehearse_option).plies
    spares = [o for o in ply.options if o.spare]
    teams = [o for o in ply.options if len(o.robots) == 2]
    assert teams and spares and ply.options[:len(teams)] == teams
    assert {o.id for o in spares} == {"rob1:spare+second", "rob2:spare+second"}
    for option in spares:
        (grip,) = option.grips
        assert option.layout == SECOND_SPARE_LAYOUT and grip.second_bar is not None
        assert option.unheld_flap_mm <= allowed_overhang_mm(NCF, cell.spec.assign)
        assert option.rehearsal is None     # one rigid tool: it cannot pull the ply apart, as one bar cannot
    (without,) = assign(plies, without_second_bars(cell), rehearse=rehearse_option).plies
    assert not any(o.spare for o in without.options)


def edited_cell(tmp_path, cell: Cell, old: str, new: str):
    """The path of a copy of ``cell``'s file with ``old`` replaced by ``new`` (its library and URDFs where they are)."""
    text = cell.path.read_text().replace(old, new, 1)
    (tmp_path / "cell.yaml").write_text(text.replace("gripper_library: grippers.yaml",
                                                     f"gripper_library: {cell.path.parent / 'grippers.yaml'}"))
    (tmp_path / "urdf").symlink_to(cell.path.parent / "urdf")
    return tmp_path / "cell.yaml"


def test_a_cell_naming_a_second_bar_the_library_does_not_have_is_refused(tmp_path, cell):
    path = edited_cell(tmp_path, cell, "second_bar: {gripper: SV-1800", "second_bar: {gripper: SV-9999")
    with pytest.raises(BadInput, match=r"robots\.0\.second_bar\.gripper: 'SV-9999' is not in"):
        load_cell(path)


def test_a_second_bar_whose_reach_is_not_a_range_is_refused(tmp_path, cell):
    path = edited_cell(tmp_path, cell, "reach_mm: [150, 1100]", "reach_mm: [900, 100]")
    with pytest.raises(BadInput, match=r"robots\.0\.second_bar: .*reach_mm must be a least and a largest distance"):
        load_cell(path)
