import lxml.html
import pytest
from factories.reports import plan_artifact

from pipeline.artifacts import Action
from pipeline.report.gantt import LANE_GAP, LANE_H, gantt_svg
from pipeline.report.order import placements, robot_lanes


def _svg(plan, robots=("rob1", "rob2")):
    rank = {p.ply: p.rank for p in placements(plan)}
    return lxml.html.fragment_fromstring(gantt_svg(plan, rank, robots=list(robots)))


def _rects(group):
    return [r for r in group.iter("rect") if r.get("x") is not None]


def test_one_lane_per_robot_in_the_cells_order():
    svg = _svg(plan_artifact([]), robots=("rob2", "rob1"))
    lanes = svg.xpath('.//g[@class="lane"]')
    assert [lane.get("data-robot") for lane in lanes] == ["rob2", "rob1"]
    assert svg.get("data-lanes") == "2"


def test_a_team_action_is_one_bar_across_both_lanes():
    svg = _svg(plan_artifact([]))
    single = svg.xpath('.//g[contains(@class, "place") and not(contains(@class, "team"))]')[0]
    team = svg.xpath('.//g[contains(@class, "place") and contains(@class, "team")]')
    assert len(team) == 1 and team[0].get("data-robots") == "rob1 rob2"
    (bar,) = _rects(team[0])
    (one,) = _rects(single)
    assert float(bar.get("height")) == pytest.approx(2 * LANE_H + LANE_GAP - 6)
    assert float(one.get("height")) == pytest.approx(LANE_H - 6)


def test_team_on_lanes_that_are_not_adjacent_is_linked():
    plan = plan_artifact([])
    plan = plan.model_copy(update={"actions": [
        Action(id="x", kind="place", ply="P1", robots=["rob1", "rob3"], option="o", start=0, duration=2)]})
    svg = _svg(plan, robots=("rob1", "rob2", "rob3"))
    (group,) = svg.xpath('.//g[contains(@class, "team")]')
    assert len(_rects(group)) == 2
    assert len(group.xpath('.//line[@class="link"]')) == 1


def test_kinds_are_drawn_apart_and_titled_with_ply_and_times():
    svg = _svg(plan_artifact([]))
    for kind in ("pick", "place", "return"):
        assert svg.xpath(f'.//g[contains(concat(" ", @class, " "), " {kind} ")]'), kind
    pick = svg.xpath('.//g[contains(@class, "pick")]')[0]
    assert "url(#" in lxml.html.tostring(pick, encoding=str)  # hatched
    titles = [t.text for t in svg.iter("title")]
    assert "place P2 — rob2 — option P2-rob2 — t 3–5 step (36–60 s)" in titles
    assert any(t.startswith("return — rob1") for t in titles)


def test_axis_in_plan_units_and_seconds():
    text = gantt_svg(plan_artifact([]), {})
    assert "t [step]" in text and "t [s]" in text and ">120<" in text
    seconds = plan_artifact([]).model_copy(update={"time_unit": "s", "step_seconds": None})
    assert "t [s]" in gantt_svg(seconds, {}) and "t [step]" not in gantt_svg(seconds, {})


def test_plans_robots_beyond_the_cell_get_lanes_too():
    assert robot_lanes(plan_artifact([]), ["rob0"]) == ["rob0", "rob1", "rob2"]


def test_placements_in_time_order():
    order = [(p.ply, p.rank) for p in placements(plan_artifact([]))]
    assert order == [("P1", 0), ("P2", 1), ("P3", 2)]
