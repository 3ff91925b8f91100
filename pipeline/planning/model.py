"""The scheduling model every approach shares: plain dataclasses, no files, no engines.

A *job* is one ply to lay. It is done by one of its *options*, each naming the
robots that handle it together (one robot, or a team) and the durations of its
three actions, in the instance's time unit:

- ``pick``: the option's robots take the ply from the table (the table holds
  one ply at a time, so picks never overlap);
- ``place``: they drive to the form and lay it; it starts only after every
  ply the job depends on has been placed (its place action has ended);
- ``return``: they drive back to the table.

A robot holds at most one ply, so each robot of the chosen option is busy
with the job from the start of its pick to the end of its return; at start
and end every robot is at the table. A :class:`Schedule` is a list of timed
:class:`Step` s; :mod:`pipeline.planning.validate` checks every rule above.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Iterable, Literal, Optional

if TYPE_CHECKING:
    from pipeline.planning.conflicts import Conflicts

Kind = Literal["pick", "place", "return"]
KINDS: tuple[Kind, ...] = ("pick", "place", "return")


@dataclass(frozen=True)
class JobOption:
    """One way to do a job: the robots (all of them take part in all three actions) and the durations;
    ``spare``: for when the job's other options are unsafe (`pipeline.artifacts.Option.spare`)."""

    id: str
    robots: tuple[str, ...]
    pick: float
    place: float
    ret: float
    spare: bool = False

    def duration(self, kind: Kind) -> float:
        return {"pick": self.pick, "place": self.place, "return": self.ret}[kind]

    def with_slots(self, slots: dict[Kind, float]) -> "JobOption":
        """This option with the durations of ``slots`` (by action kind) instead of its own."""
        fields = {"pick": "pick", "place": "place", "return": "ret"}
        return replace(self, **{fields[kind]: value for kind, value in slots.items()}) if slots else self

    @property
    def total(self) -> float:
        """Busy time of each of its robots: pick + place + return."""
        return self.pick + self.place + self.ret


@dataclass(frozen=True)
class Job:
    """A ply to lay: its options and the plies that must be placed before it (direct dependencies)."""

    name: str
    options: tuple[JobOption, ...]
    predecessors: tuple[str, ...] = ()

    def option(self, option_id: str) -> JobOption:
        for option in self.options:
            if option.id == option_id:
                return option
        raise KeyError(f"job {self.name}: no option {option_id!r}")


@dataclass(frozen=True)
class Instance:
    """A scheduling instance. ``jobs`` are in stacking (plybook) order.

    ``resolution`` is the number of ticks per time unit every duration is a
    whole multiple of (1 for abstract steps, 100 for kinematic seconds rounded
    up to centiseconds), so that exact integer schedulers see the same numbers.

    ``conflicts`` (`pipeline.planning.conflicts.Conflicts`, or None) are the rules that keep the
    robots apart; under them a job's return starts when its place ends (see that module).
    """

    robots: tuple[str, ...]
    jobs: tuple[Job, ...]
    time_unit: Literal["step", "s"] = "step"
    resolution: int = 1
    conflicts: Optional["Conflicts"] = None

    def __post_init__(self):
        names = [j.name for j in self.jobs]
        if len(set(names)) != len(names):
            raise ValueError("job names are not unique")
        known = set(names)
        for job in self.jobs:
            if not job.options:
                raise ValueError(f"job {job.name} has no option")
            for option in job.options:
                stray = set(option.robots) - set(self.robots)
                if stray or not option.robots or len(set(option.robots)) != len(option.robots):
                    raise ValueError(f"job {job.name} option {option.id}: robots {option.robots} not distinct robots of {self.robots}")
                if min(option.pick, option.place, option.ret) <= 0:
                    raise ValueError(f"job {job.name} option {option.id}: durations must be positive")
            missing = set(job.predecessors) - known
            if missing:
                raise ValueError(f"job {job.name} depends on unknown {sorted(missing)}")

    def job(self, name: str) -> Job:
        for job in self.jobs:
            if job.name == name:
                return job
        raise KeyError(name)

    def with_conflicts(self, conflicts: Optional["Conflicts"], leave_out: Iterable[tuple[str, str]] = ()) -> "Instance":
        """This instance under ``conflicts``, without the options ``leave_out`` ((job, option) pairs)."""
        out = set(leave_out)
        jobs = tuple(replace(job, options=tuple(o for o in job.options if (job.name, o.id) not in out))
                     for job in self.jobs)
        return replace(self, jobs=jobs, conflicts=conflicts)

    @property
    def unconstrained(self) -> "Instance":
        """The same instance without conflicts (its options as they are)."""
        return replace(self, conflicts=None)

    def ticks(self, duration: float) -> int:
        """A duration in whole ticks of the resolution."""
        return int(round(duration * self.resolution))


@dataclass(frozen=True)
class Step:
    """One timed action of a schedule."""

    kind: Kind
    job: str
    option: str
    robots: tuple[str, ...]
    start: float
    duration: float

    @property
    def end(self) -> float:
        return self.start + self.duration


@dataclass
class Schedule:
    """Timed steps (any order) and, for a plan that came from a planner, its makespan before any post-pass."""

    steps: list[Step] = field(default_factory=list)
    makespan_as_planned: Optional[float] = None

    @property
    def makespan(self) -> float:
        return max((s.end for s in self.steps), default=0.0)

    def sorted(self) -> list[Step]:
        order = {k: i for i, k in enumerate(KINDS)}
        return sorted(self.steps, key=lambda s: (s.start, order[s.kind], s.job))


def steps_of(job: Job, option: JobOption, pick_start: float, place_start: float, return_start: float) -> list[Step]:
    """The three steps of a job done by ``option`` at the given start times."""
    return [
        Step("pick", job.name, option.id, option.robots, pick_start, option.pick),
        Step("place", job.name, option.id, option.robots, place_start, option.place),
        Step("return", job.name, option.id, option.robots, return_start, option.ret),
    ]


def topological_jobs(instance: Instance) -> list[Job]:
    """Jobs in an order that respects the dependencies, keeping the stacking order where it can."""
    import networkx as nx

    graph = nx.DiGraph()
    index = {job.name: i for i, job in enumerate(instance.jobs)}
    graph.add_nodes_from(index)
    for job in instance.jobs:
        graph.add_edges_from((pred, job.name) for pred in job.predecessors)
    return [instance.job(name) for name in nx.lexicographical_topological_sort(graph, key=index.__getitem__)]


def best_option(job: Job, among: Optional[Iterable[JobOption]] = None) -> JobOption:
    """The option with the least busy time (pick + place + return), then the fewest robots; ties: first listed."""
    options = list(among if among is not None else job.options)
    return min(options, key=lambda o: (o.total, len(o.robots)))


def spares(instance: Instance) -> set[tuple[str, str]]:
    """(job, option) of every spare (`JobOption.spare`) in a job that has an option that is not one:
    with no robot in another's way, the spares are not taken (`spare_layouts`), so the unconstrained
    optimum that plan.json gives beside the plan does not count them either."""
    return {(job.name, o.id) for job in instance.jobs if not all(o.spare for o in job.options)
            for o in job.options if o.spare}


def spare_layouts(instance: Instance, unsafe) -> set[tuple[str, str]]:
    """(job, option) of every option that a safe option of the same robots precedes in its job, and
    of every spare (`JobOption.spare`) in a job with a safe option that is not: a team's second
    layout (`pipeline.cell.assign`, ``rob1+rob2:across``) and one robot's bar beside a team
    (``rob1:spare``) are there for when the first are unsafe. The planners cannot tell two layouts
    apart (they take the same slots), so a second one left in would be taken as often as the
    preferred one; and a spare, which frees a robot, would be taken for the time it saves."""
    spare = set()
    for job in instance.jobs:
        safe = [o for o in job.options if (job.name, o.id) not in unsafe]
        keep_spares = all(o.spare for o in safe)
        seen: list[tuple[str, ...]] = []
        for option in safe:
            # a later spare that needs every robot of an earlier safe one (a team's layout that the
            # rehearsal expects to fold, after one robot's spare) is there for when that one is unsafe
            later = option.spare and any(set(s) <= set(option.robots) for s in seen)
            if option.robots in seen or (option.spare and not keep_spares) or later:
                spare.add((job.name, option.id))
            else:
                seen.append(option.robots)
    return spare
