"""The coarse rehearsal of a grip layout (`pipeline.physics.grasps`): pick, hang, lay down, settle."""

import numpy as np
import pytest
import shapely.affinity

from factories.cells import NCF, default_motion, make_plies, rectangle
from pipeline.cell.assign import assign
from pipeline.cell.form import PlyForm, table_placement
from pipeline.cell.model import load_cell
from pipeline.cell.mold import place_mold
from pipeline.geometry.pose import apply
from pipeline.physics import grasps
from pipeline.physics.fabric import FabricMaterial


@pytest.fixture(scope="module")
def cell():
    return load_cell()


def bars_at(form: PlyForm, index: int, across_mm, mold, length_mm=1800.0):
    """Bars along the mold axis (developable x) at developable ``across_mm`` (s) of the ply's middle."""
    motion = default_motion(index)
    bars = []
    for s in across_mm:
        centre = motion.forward(np.array([[s, 1000.0]]))[0]
        axis = motion.forward(np.array([[s, 1001.0]]))[0] - centre
        drop = apply(mold.X_CP, form.to_part(centre[None]))[0]
        bars.append(grasps.HeldBar(tuple(centre), tuple(axis), length_mm, 120.0, tuple(drop)))
    return bars


def rehearse(cell, tool: str, across_mm, spacing_mm=None, model=grasps.COARSE, lay_down=False):
    plies = make_plies([rectangle(800, 1600)], tool=tool)
    mold = place_mold(plies, cell.spec.mold)
    form = PlyForm(plies.plies[0], mold)
    table = table_placement(form, cell.spec.table, form.mold_axis_2d())
    bars = bars_at(form, 0, across_mm, mold)
    return grasps.rehearse(form.nodes_2d, form.triangles, apply(mold.X_CP, form.nodes_3d), mold,
                           FabricMaterial.from_props(NCF), bars, table.X_CF_mm(), cell.spec.table, spacing_mm, model,
                           lay_down)


@pytest.mark.parametrize("lay_down", [False, True])
@pytest.mark.parametrize("tool", ["plane", "cylinder"])
def test_two_bars_at_the_rims_lay_the_ply_where_it_belongs(cell, tool, lay_down):
    result = rehearse(cell, tool, (-340.0, 340.0), spacing_mm=675.0, lay_down=lay_down)
    assert result.folded_triangles == 0
    assert result.placement_mean_mm < 2.0 and result.placement_max_mm < 5.0
    assert 0.0 < result.max_strain < NCF.max_strain
    assert 0.0 < result.sag_mm < 200.0          # the hammock between the bars
    assert 0.0 < result.max_load_N < 50.0       # half a 0.38 kg ply and the hammock's pull


@pytest.mark.parametrize("tool", ["plane", "cylinder"])
def test_one_bar_down_the_middle_leaves_flaps_that_fold_when_laid(cell, tool):
    # 340 mm either side of the bar: nearly eight bending lengths of a 300 g/m² NCF, hanging down
    result = rehearse(cell, tool, (0.0,))
    assert result.sag_mm > 300.0
    assert result.folded_triangles > 0 and result.placement_max_mm > 100.0


def test_the_full_cloth_agrees_with_the_coarse_one_on_both_layouts(cell):
    rims = rehearse(cell, "plane", (-340.0, 340.0), spacing_mm=675.0, model=grasps.FULL)
    middle = rehearse(cell, "plane", (0.0,), model=grasps.FULL)
    assert rims.folded_triangles == 0 and rims.placement_max_mm < 5.0
    assert middle.folded_triangles > 0
    assert rims.particles > 2 * rehearse(cell, "plane", (-340.0, 340.0), spacing_mm=675.0).particles
    assert rims.cost < middle.cost


def test_bars_oblique_on_a_curved_form_are_carried_as_they_picked(cell):
    # a 345 x 1100 mm ply 50 degrees oblique to the axis of a concave tool: its long rims are the
    # team's, and their drop poses lie on different slopes of the form, pitched against each other;
    # carried straight into that pitch the two bars pulled the fabric between them apart (8.9 %
    # strain); the robots carry them at the angle they picked at until the drop turns each onto its
    # pose (`pipeline.cell.motion.bars_as_carried`), and so does the rehearsal: both layouts carry it
    shape = shapely.affinity.rotate(rectangle(345, 1100, centre=(500, 1000)), 50)
    result = assign(make_plies([shape], tool="cylinder"), cell, rehearse=grasps.rehearse_option).plies[0]
    teams = [o for o in result.options if not o.spare]
    assert {o.id for o in teams} == {"rob1+rob2", "rob1+rob2:across"} and not result.dropped
    along = next(o for o in teams if o.id == "rob1+rob2")
    assert along.rehearsal.max_strain < 0.1 * NCF.max_strain
    assert along.rehearsal.placement_mean_mm < 2.0 and along.rehearsal.folded_triangles == 0
