"""Baseline, left shift, bounds and the exact CP-SAT scheduler on instances with hand-computed optima."""

import pytest

from pipeline.planning import cpsat
from pipeline.planning.schedule import cheap_lower_bound, left_shift, traditional
from pipeline.planning.synthetic import synthetic_instance
from pipeline.planning.validate import validate_schedule
from factories.instances import chain_of_singles, singles_on_one_robot, two_singles_and_a_team

CASES = [(two_singles_and_a_team, 9), (singles_on_one_robot, 12), (chain_of_singles, 8)]


@pytest.mark.parametrize("factory, optimum", CASES)
def test_cpsat_proves_the_hand_computed_optimum(factory, optimum):
    instance = factory()
    result = cpsat.solve(instance, 10)
    assert result.status == "optimal"
    validate_schedule(instance, result.schedule)
    assert result.schedule.makespan == optimum
    assert result.lower_bound == optimum


@pytest.mark.parametrize("factory, optimum", CASES)
def test_bounds_and_baseline_bracket_the_optimum(factory, optimum):
    instance = factory()
    baseline = traditional(instance)
    validate_schedule(instance, baseline)
    assert baseline.makespan == 4 * 3  # one ply at a time, 4 steps each
    assert cheap_lower_bound(instance) <= optimum <= baseline.makespan


def test_left_shift_keeps_order_and_only_moves_earlier():
    instance = two_singles_and_a_team()
    spread = traditional(instance)
    # the baseline with s2 handed to the other robot: left shift overlaps s1 and s2
    steps = [s if s.job != "s2" else type(s)(s.kind, s.job, "solo-B", ("B",), s.start, s.duration) for s in spread.steps]
    shifted = left_shift(instance, steps)
    validate_schedule(instance, shifted)
    assert shifted.makespan == 9
    assert all(a.start <= b.start for a, b in zip(shifted.steps, steps))


def test_three_robot_instance_and_pooled_model_agree_with_per_robot_model():
    instance = synthetic_instance(8, robots=("r1", "r2", "r3"), seed=3)
    assert cpsat.interchangeable(instance)
    pooled = cpsat.solve(instance, 10)
    validate_schedule(instance, pooled.schedule)
    # the same instance with one extra option that breaks the symmetry only trivially
    # (a duplicate of the first robot's option) goes through the per-robot model
    from dataclasses import replace

    job = instance.jobs[0]
    extra = replace(job.options[0], id="dup", pick=job.options[0].pick + 1)
    skewed = replace(instance, jobs=(replace(job, options=job.options + (extra,)),) + instance.jobs[1:])
    assert not cpsat.interchangeable(skewed)
    per_robot = cpsat.solve(skewed, 10)
    validate_schedule(skewed, per_robot.schedule)
    assert pooled.status == per_robot.status == "optimal"
    assert per_robot.schedule.makespan == pooled.schedule.makespan


def test_cpsat_timeout_keeps_the_best_schedule_and_a_bound():
    instance = synthetic_instance(100, seed=1)
    result = cpsat.solve(instance, 0.3)
    assert result.status == "timeout"
    validate_schedule(instance, result.schedule)
    assert result.lower_bound < result.schedule.makespan


@pytest.mark.parametrize("n", [8, 23, 60])
def test_greedy_list_schedule_is_valid_and_beats_the_baseline(n):
    from pipeline.planning.schedule import greedy

    instance = synthetic_instance(n, seed=n)
    schedule = greedy(instance)
    validate_schedule(instance, schedule)
    assert cheap_lower_bound(instance) <= schedule.makespan < traditional(instance).makespan
