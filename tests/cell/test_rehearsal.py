"""The assignment chooses grip layouts by their rehearsal: drops those that tear or fold, keeps the least cost."""

import pytest

from factories.cells import NCF, l_shape, make_plies, rectangle, with_rules, without_second_bars
from pipeline.artifacts import Rehearsal
from pipeline.cell.assign import assign
from pipeline.cell.candidates import ACROSS_TAG, SINGLE_LAYOUT, SPARE_LAYOUT, TEAM_LAYOUTS
from pipeline.cell.grippers import allowed_overhang_mm, bending_length_mm, folding_flap_mm
from pipeline.cell.model import load_cell
from pipeline.physics.grasps import rehearse_option


@pytest.fixture(scope="module")
def cell():
    return load_cell()


def figures(folded=0, strain=0.005, mean=0.5, sag=100.0) -> Rehearsal:
    return Rehearsal(sag_mm=sag, max_strain=strain, max_load_N=20.0, placement_mean_mm=mean,
                     placement_max_mm=300.0 if folded else 2.0, folded_triangles=folded, particles=100)


def stub(by_layout: dict):
    """A rehearsal that answers by the option's layout name (the policy under test, not the cloth)."""
    seen = []

    def rehearse(form, option, material, table, cell):
        seen.append((form.ply.name, option.id, option.layout))
        return by_layout[option.layout]
    rehearse.seen = seen
    return rehearse


def test_a_strip_longer_than_a_bar_is_carried_by_its_ends_once_the_layout_is_rehearsed(cell):
    plies = make_plies([rectangle(300, 2600, centre=(0.0, 5000.0))], tool="plane")
    no_spare = with_rules(cell, spare_overhang_bending_lengths=cell.spec.assign.overhang_bending_lengths)
    (unrehearsed,) = assign(plies, no_spare).plies
    assert "too large" in unrehearsed.infeasible_reason
    (ply,) = assign(plies, no_spare, rehearse=rehearse_option).plies
    (option,) = ply.options
    assert option.layout == TEAM_LAYOUTS[True] and option.robots == ["rob1", "rob2"] and option.id == "rob1+rob2:across"
    assert option.rehearsal is not None and option.rehearsal.particles > 0
    # the bars across its two ends, each leaving the overhang the size rule allows beyond it (rim_inset
    # × 2600 mm would leave more)
    edge = 0.5 * cell.gripper("SV-2400").width_mm + allowed_overhang_mm(NCF, cell.spec.assign)
    assert edge < cell.spec.assign.rim_inset * 2600
    assert option.spacing_mm == pytest.approx(2600 - 2 * edge, abs=1.0)


def test_every_option_carries_its_rehearsal_and_its_layout(cell):
    plies = make_plies([rectangle(240, 1200), rectangle(1400, 1800, centre=(0.0, 3000.0))])
    result = assign(plies, cell, rehearse=rehearse_option)
    single, team = result.plies
    assert {o.layout for o in single.options} == {SINGLE_LAYOUT} and len(single.options) == 2
    assert all(o.rehearsal is None for o in single.options)       # one bar: nothing to compare, nothing to tear
    assert team.options and team.options[0].layout in TEAM_LAYOUTS.values()
    for option in team.options:
        assert option.rehearsal.particles > 0 and option.rehearsal.max_strain < NCF.max_strain
    assert team.options[0].rehearsal.folded_triangles < 2     # the best: whatever the others fold, not it


def test_a_ply_every_layout_tears_is_infeasible_with_that_reason(cell):
    brittle = NCF.model_copy(update={"name": "BRITTLE", "max_strain": 1e-5})
    plies = make_plies([rectangle(1400, 1800)], materials=(brittle,))
    (ply,) = assign(plies, cell, rehearse=rehearse_option).plies
    assert ply.options == []
    assert ply.infeasible_reason.startswith("no grip layout carries it within limits")
    assert "tears away" in ply.infeasible_reason and TEAM_LAYOUTS[False] in ply.infeasible_reason


def test_a_team_s_layouts_are_all_kept_the_least_cost_first(cell):
    plies = make_plies([rectangle(1400, 1800)])
    for better in (False, True):
        rehearse = stub({TEAM_LAYOUTS[better]: figures(mean=0.3), TEAM_LAYOUTS[not better]: figures(mean=25.0)})
        (ply,) = assign(plies, cell, rehearse=rehearse).plies
        first, second = ply.options
        assert first.layout == TEAM_LAYOUTS[better] and first.rehearsal.placement_mean_mm == 0.3
        assert second.layout == TEAM_LAYOUTS[not better]
        assert {first.id, second.id} == {"rob1+rob2", f"rob1+rob2:{ACROSS_TAG}"}
        assert sorted(layout for _, _, layout in rehearse.seen) == sorted(TEAM_LAYOUTS.values())


def test_a_team_layout_that_fails_is_dropped_and_the_other_kept(cell):
    plies = make_plies([rectangle(1400, 1800)])
    rehearse = stub({TEAM_LAYOUTS[False]: figures(strain=0.2), TEAM_LAYOUTS[True]: figures()})
    (ply,) = assign(plies, cell, rehearse=rehearse).plies
    (option,) = ply.options
    assert option.layout == TEAM_LAYOUTS[True] and option.id == f"rob1+rob2:{ACROSS_TAG}"
    assert any(d.startswith("rob1+rob2 (rims along the mold axis): it tears away") for d in ply.dropped)


def test_a_single_robot_s_bar_is_not_rehearsed(cell):
    plies = make_plies([rectangle(240, 1200)])
    rehearse = stub({})
    (ply,) = assign(plies, cell, rehearse=rehearse).plies
    assert [o.id for o in ply.options] == ["rob1", "rob2"] and rehearse.seen == []


def test_a_predicted_fold_ranks_a_layout_but_drops_none(cell):
    # a fold 300 mm off at its worst node puts the other team layout first; both stay
    plies = make_plies([rectangle(1400, 1800)])
    rehearse = stub({TEAM_LAYOUTS[False]: figures(folded=9), TEAM_LAYOUTS[True]: figures()})
    result = assign(plies, cell, rehearse=rehearse)
    assert [o.layout for o in result.plies[0].options] == [TEAM_LAYOUTS[True], TEAM_LAYOUTS[False]]
    assert result.warnings == [] and result.plies[0].dropped == []


def test_a_layout_barely_better_than_the_rims_along_the_axis_does_not_replace_them(cell):
    plies = make_plies([rectangle(1400, 1800)])
    corner = figures(folded=1).model_copy(update={"placement_max_mm": 110.0})   # one corner of the coarse mesh
    rehearse = stub({TEAM_LAYOUTS[False]: corner, TEAM_LAYOUTS[True]: figures(mean=0.3)})
    (ply,) = assign(plies, cell, rehearse=rehearse).plies
    assert [o.layout for o in ply.options] == [TEAM_LAYOUTS[False], TEAM_LAYOUTS[True]]


def test_a_layout_the_cloth_cannot_rehearse_is_kept_and_ranked_last(cell):
    plies = make_plies([rectangle(1400, 1800)])

    def rehearse(form, option, material, table, cell_):
        if option.layout == TEAM_LAYOUTS[False]:
            raise ValueError("the coarse cloth diverged")
        return figures()

    (ply,) = assign(plies, cell, rehearse=rehearse).plies
    assert [o.layout for o in ply.options] == [TEAM_LAYOUTS[True], TEAM_LAYOUTS[False]]
    assert ply.options[1].rehearsal is None and ply.dropped == []


def test_a_layout_whose_unheld_flap_folds_goes_after_one_whose_flap_does_not(cell):
    # an L with a narrow notch: the rims along the axis leave its leg's corner unheld further out
    # than 3.5 bending lengths, the rims across it do not; the cloth finds both alike
    limit = folding_flap_mm(NCF, cell.spec.assign)
    assert limit == pytest.approx(3.5 * bending_length_mm(NCF))
    plies = make_plies([l_shape(1400, 1800, 250, 900)], tool="plane")
    result = assign(plies, cell, rehearse=stub({layout: figures() for layout in TEAM_LAYOUTS.values()}))
    first, second = result.plies[0].options
    assert first.layout == TEAM_LAYOUTS[True] and first.unheld_flap_mm < limit < second.unheld_flap_mm
    assert second.layout == TEAM_LAYOUTS[False] and result.warnings == []
    # the same figures on a rectangle keep the rims along the axis first
    (square,) = assign(make_plies([rectangle(1400, 1800)], tool="plane"),
                       cell, rehearse=stub({layout: figures() for layout in TEAM_LAYOUTS.values()})).plies
    assert square.options[0].layout == TEAM_LAYOUTS[False]


def test_a_ply_whose_every_layout_leaves_a_folding_flap_is_kept_with_a_warning_naming_it(cell):
    plies = make_plies([l_shape(1600, 1600, 800, 800)], tool="plane")
    result = assign(plies, without_second_bars(cell), rehearse=stub({layout: figures() for layout in TEAM_LAYOUTS.values()}))
    (ply,) = result.plies
    assert len(ply.options) == 2 and ply.infeasible_reason is None
    assert all(o.unheld_flap_mm > folding_flap_mm(NCF, cell.spec.assign) for o in ply.options)
    (warning,) = result.warnings
    assert warning.startswith(f"ply {ply.name!r} is expected to fold when laid")
    assert all(f"{o.id} {o.unheld_flap_mm:.0f} mm" in warning for o in ply.options) and "third grip" in warning


def test_of_layouts_that_all_leave_a_folding_flap_the_shortest_flap_goes_first(cell):
    # the coarse cloth prefers the rims along the axis, but both flaps fold: the shorter one folds least
    plies = make_plies([l_shape(1200, 1600, 500, 800)], tool="plane")
    rehearse = stub({TEAM_LAYOUTS[False]: figures(mean=0.2), TEAM_LAYOUTS[True]: figures(folded=9, mean=30.0)})
    (ply,) = assign(plies, without_second_bars(cell), rehearse=rehearse).plies
    first, second = ply.options
    assert folding_flap_mm(NCF, cell.spec.assign) < first.unheld_flap_mm < second.unheld_flap_mm
    assert first.layout == TEAM_LAYOUTS[True]


def test_a_ply_only_a_team_takes_within_the_size_rule_gets_one_bar_as_the_team_s_spare(cell):
    c = bending_length_mm(NCF)
    bar = cell.gripper("SV-2400").width_mm
    # across: wider than one bar takes with 2c on each side, narrower than with 3c; then one wider than that
    narrow, wide = bar + 5 * c, bar + 7 * c
    plies = make_plies([rectangle(narrow, 1000), rectangle(wide, 1000, centre=(0.0, 3000.0))])
    cell = without_second_bars(cell)     # one robot's two bars are a spare too (tests/cell/test_second_bar.py)
    (taken, not_taken) = assign(plies, cell, rehearse=rehearse_option).plies
    teams = [o for o in taken.options if len(o.robots) == 2]
    spares = [o for o in taken.options if o.spare]
    assert teams and spares and taken.options == teams + spares     # the team's layouts first, the spares after
    assert not any(o.spare for o in teams)
    for option in spares:
        assert option.layout == SPARE_LAYOUT and option.id == f"{option.robots[0]}:spare"
        assert option.rehearsal is not None and option.rehearsal.particles > 0
    assert not_taken.options and not any(o.spare for o in not_taken.options)
    # a spare overhang no wider than the size rule's offers none
    no_spare = with_rules(cell, spare_overhang_bending_lengths=cell.spec.assign.overhang_bending_lengths)
    (team_only, _) = assign(plies, no_spare).plies
    assert team_only.options and not any(o.spare or len(o.robots) == 1 for o in team_only.options)


def test_a_team_s_spare_does_not_hide_a_fold_that_the_team_s_layouts_leave(cell):
    from pipeline.cell.assign import fold_warnings
    c, bar = bending_length_mm(NCF), cell.gripper("SV-2400").width_mm
    plies = make_plies([rectangle(bar + 5 * c, 1000)])
    (ply,) = assign(plies, cell).plies
    assert any(o.spare for o in ply.options) and any(not o.spare for o in ply.options)
    long_flap = 2 * folding_flap_mm(NCF, cell.spec.assign)

    def flaps(team_mm, spare_mm):
        options = [o.model_copy(update={"unheld_flap_mm": spare_mm if o.spare else team_mm}) for o in ply.options]
        return fold_warnings(plies, [ply.model_copy(update={"options": options})], cell)

    assert flaps(team_mm=long_flap, spare_mm=0.0)                # the plan lays it by a team: it folds
    assert not flaps(team_mm=0.0, spare_mm=long_flap)            # the spare's flap only when the team is unsafe
    assert not flaps(team_mm=0.0, spare_mm=0.0)


def test_the_layouts_after_the_best_follow_by_the_same_rule():
    # the plan takes a later layout where the earlier ones are unsafe: after the best, a layout whose
    # flap folds goes after one whose flap does not, whatever their order
    from types import SimpleNamespace

    from pipeline.cell.assign import ranked

    def option(name, flap, mean):
        return SimpleNamespace(id=name, robots=["rob1", "rob2"], unheld_flap_mm=flap, grips=[],
                               rehearsal=figures(mean=mean))

    across, along, third = option("across", 10.0, 0.1), option("along", 400.0, 0.5), option("third", 100.0, 0.9)
    order = ranked([across, along, third], folding=lambda o: o.unheld_flap_mm > 300.0)
    assert [o.id for o in order] == ["across", "third", "along"]


def test_of_layouts_the_rehearsal_cannot_tell_apart_the_one_leaving_less_unheld_goes_first():
    # the coarse cloth does not foresee a flap's fold: within LAYOUT_MARGIN of the preferred layout's
    # cost, one whose unheld flap is shorter by more than a bending length goes first
    from types import SimpleNamespace

    from pipeline.cell.assign import LAYOUT_MARGIN, ranked

    def option(name, flap, mean):
        return SimpleNamespace(id=name, robots=["rob1", "rob2"], unheld_flap_mm=flap, grips=[],
                               rehearsal=figures(mean=mean))

    c = bending_length_mm(NCF)
    def order(*options):
        return [o.id for o in ranked(list(options), folding=lambda o: False, shorter_flap_mm=c)]

    assert order(option("along", 2 * c, 1.0), option("second", 0.4 * c, 1.0)) == ["second", "along"]
    assert order(option("along", 2 * c, 1.0), option("second", 1.2 * c, 1.0)) == ["along", "second"]   # within c
    near = 1.0 + 0.9 * LAYOUT_MARGIN        # the cost counts the mean error one for one: within the margin
    assert order(option("along", 2 * c, 1.0), option("second", 0.4 * c, near)) == ["second", "along"]
    assert order(option("along", 2 * c, 1.0), option("second", 0.4 * c, 1.0 + 2 * LAYOUT_MARGIN)) == ["along", "second"]
    # the shortest of those, and of equal flaps the earlier
    assert order(option("along", 3 * c, 1.0), option("across", c, 1.0), option("second", 0.5 * c, 1.0),
                 option("third", 0.5 * c, 1.0)) == ["second", "third", "across", "along"]
    # without the margin (the default) the preference stands
    assert [o.id for o in ranked([option("along", 2 * c, 1.0), option("second", 0.4 * c, 1.0)],
                                 folding=lambda o: False)] == ["along", "second"]


def test_of_layouts_the_rehearsal_cannot_tell_apart_the_one_whose_ply_hangs_less_deep_goes_first():
    # the coarse cloth does not foresee the folds of a ply that hangs deep: within LAYOUT_MARGIN of the
    # preferred layout's cost, one hanging less deep by more than the drop's approach goes first, and
    # the shorter-flap rule then keeps to the layouts hanging no deeper than that by the approach
    # (s9044's Ply_P004: its rims across the axis hung 517 mm and folded, its rims along with a second bar
    # 170 mm, laid within 0.5 mm)
    from types import SimpleNamespace

    from pipeline.cell.assign import LAYOUT_MARGIN, ranked

    def option(name, sag, flap=50.0, mean=1.0):
        return SimpleNamespace(id=name, robots=["rob1", "rob2"], unheld_flap_mm=flap, grips=[],
                               rehearsal=figures(mean=mean, sag=sag))

    def order(*options, approach=100.0):
        return [o.id for o in ranked(list(options), folding=lambda o: False, shorter_flap_mm=40.0,
                                     shallower_mm=approach)]

    assert order(option("across", 517.0), option("second", 170.0)) == ["second", "across"]
    assert order(option("across", 250.0), option("second", 170.0)) == ["across", "second"]   # within the approach
    assert order(option("across", 517.0), option("second", 170.0, mean=1.0 + 2 * LAYOUT_MARGIN)) == ["across", "second"]
    # the shallowest of those; then a shorter flap only among layouts hanging no deeper by the approach
    assert order(option("along", 600.0), option("across", 300.0), option("second", 150.0)) \
        == ["second", "across", "along"]
    assert order(option("along", 500.0, flap=150.0), option("second", 150.0, flap=150.0),
                 option("across", 400.0, flap=20.0)) == ["second", "across", "along"]
    assert order(option("along", 500.0, flap=150.0), option("second", 150.0, flap=150.0),
                 option("across", 200.0, flap=20.0)) == ["across", "second", "along"]
    # without the approach (the default) the preference stands
    assert [o.id for o in ranked([option("across", 517.0), option("second", 170.0)], folding=lambda o: False)] \
        == ["across", "second"]


def test_a_layout_that_strains_its_ply_goes_behind_one_that_does_not():
    # the rims along the axis first, unless the rehearsal stretches the ply beyond STRAIN_SHARE of
    # what its material holds and the rims across do not (the coarse cloth's strain runs low)
    from types import SimpleNamespace

    from pipeline.cell.assign import STRAIN_SHARE, ranked, strains

    def option(name, strain):
        return SimpleNamespace(id=name, robots=["rob1", "rob2"], unheld_flap_mm=50.0, grips=[],
                               rehearsal=figures(strain=strain))

    limit = NCF.max_strain
    along, across = option("along", 0.75 * limit), option("across", 0.2 * limit)
    assert strains(along, NCF) and not strains(across, NCF) and STRAIN_SHARE < 0.75
    order = ranked([along, across], folding=lambda o: False, straining=lambda o: strains(o, NCF))
    assert [o.id for o in order] == ["across", "along"]
    both = [option("along", 0.75 * limit), option("across", 0.8 * limit)]   # both strain: the order stands
    assert [o.id for o in ranked(both, folding=lambda o: False, straining=lambda o: strains(o, NCF))] == ["along", "across"]
    assert [o.id for o in ranked([along, across], folding=lambda o: False)] == ["along", "across"]


def test_a_team_layout_expected_off_its_place_goes_behind_a_spare_that_is_not(cell):
    # a narrow ply: its rims along the axis lay it well, its rims across it fold in the rehearsal,
    # one robot's two bars (no rehearsal: a rigid tool) are its spare; the layout across follows the spare
    from types import SimpleNamespace

    from pipeline.cell.assign import behind_spares

    def option(name, mean=None, spare=False):
        return SimpleNamespace(id=name, spare=spare, rehearsal=None if mean is None else figures(mean=mean))

    along, across = option("rob1+rob2", mean=0.1), option("rob1+rob2:across", mean=33.0)
    two_bars = option("rob2:spare+second", spare=True)
    order = behind_spares([along, across], [two_bars], cell)
    assert [o.id for o in order] == ["rob1+rob2", "rob2:spare+second", "rob1+rob2:across"]
    assert across.spare and not along.spare
    # a spare no better than the team's layouts changes nothing
    across.spare = False
    folding_spare = option("rob1:spare", mean=40.0, spare=True)
    assert [o.id for o in behind_spares([along, across], [folding_spare], cell)] == \
        ["rob1+rob2", "rob1+rob2:across", "rob1:spare"]
    assert not across.spare


def test_plies_assigned_side_by_side_get_what_they_get_one_by_one(cell):
    # each worker thread has robot models of its own, and the meshes the cloth keeps are copied out:
    # a team ply, an L, a strip and a sheet give the same assignment either way
    plies = make_plies([rectangle(1400, 1800), l_shape(1300, 1500, 550, 600, centre=(-100, 1100)),
                        rectangle(240, 1200, centre=(0.0, 3000.0)),
                        rectangle(900, 1400, centre=(0.0, -2500.0))])
    one_by_one = assign(plies, cell, rehearse=rehearse_option, workers=1)
    side_by_side = assign(plies, cell, rehearse=rehearse_option, workers=4)
    assert [p.model_dump() for p in side_by_side.plies] == [p.model_dump() for p in one_by_one.plies]
    assert side_by_side.warnings == one_by_one.warnings
    assert sum(o.rehearsal is not None for p in one_by_one.plies for o in p.options) >= 3
