"""Tiny scheduling instances with optima computed by hand."""

from pipeline.planning.model import Instance, Job, JobOption

ROBOTS = ("A", "B")


def solo(*robots, pick=1, place=2, ret=1):
    return tuple(JobOption(f"solo-{r}", (r,), pick, place, ret) for r in robots)


def team(*robots, pick=1, place=2, ret=1):
    return (JobOption("team", tuple(robots), pick, place, ret),)


def two_singles_and_a_team() -> Instance:
    """s1, s2 (either robot), t (both) placed after s1.

    Optimum 9: s1 on one robot [0, 4], s2 on the other [1, 5] (the table is
    busy until 1), then t [5, 9]; t cannot overlap anything, and robot energy
    alone gives 8.
    """
    return Instance(
        ROBOTS,
        (
            Job("s1", solo("A", "B")),
            Job("s2", solo("A", "B")),
            Job("t", team("A", "B"), ("s1",)),
        ),
    )


def singles_on_one_robot() -> Instance:
    """s1 and s2 only on A, t with both: nothing can overlap, optimum 12 (the per-robot CP-SAT model)."""
    return Instance(
        ROBOTS,
        (
            Job("s1", solo("A")),
            Job("s2", solo("A")),
            Job("t", team("A", "B"), ("s1",)),
        ),
    )


def chain_of_singles() -> Instance:
    """s1 → s2 → s3, either robot each.

    Optimum 8: s1 [0, 4] on A; s2 on B picks at 1, waits, places [3, 5],
    returns [5, 6]; s3 on A picks [4, 5], places [5, 7], returns [7, 8].
    """
    return Instance(
        ROBOTS,
        (
            Job("s1", solo("A", "B")),
            Job("s2", solo("A", "B"), ("s1",)),
            Job("s3", solo("A", "B"), ("s2",)),
        ),
    )
