"""The ``layup`` command: one subcommand per stage, and ``run`` for all of them.

Rich progress and the mapping of errors to exit codes live only here.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from enum import Enum
from pathlib import Path
from typing import Iterator, Optional

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from pipeline import __version__, resources
from pipeline.artifacts import APPROACHES
from pipeline.errors import LayupError

app = typer.Typer(add_completion=False, no_args_is_help=True, help=__doc__.split("\n")[0])
console = Console(stderr=True)

Approach = Enum("Approach", {name: name for name in APPROACHES}, type=str)
"""The planning approaches (``pipeline.artifacts.APPROACHES``) as the options' choices."""


class Durations(str, Enum):
    abstract = "abstract"
    kinematic = "kinematic"


class Camera(str, Enum):
    overview = "overview"
    table = "table"
    mold = "mold"


def _show_version(value: bool) -> None:
    if value:
        typer.echo(f"layup {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    version: bool = typer.Option(False, "--version", callback=_show_version, is_eager=True,
                                 help="print the version and exit"),
) -> None:
    """From a CATIA composites plybook to a scheduled, simulated robot lay-up."""


CLEARANCE_HELP = "mm the robots keep apart (default: the cell's clearance_mm)"
MATERIALS_HELP = "a material library (the schema of data/materials.json) over the bundled one"
SIDE_HELP = "the plies' side when the plybook is ambiguous: inside|outside (cylinder), up|down (plane)"


def default_run_dir(plybook: Path) -> Path:
    return Path("runs") / Path(plybook).stem


@contextmanager
def progress_bar() -> Iterator:
    """A rich progress display and the ``progress(label, done, total)`` callback that feeds it."""
    tasks: dict[str, int] = {}
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:.0f}/{task.total:.0f}"),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,
    ) as bar:

        def update(label: str, done: float, total: float) -> None:
            if label not in tasks:
                tasks[label] = bar.add_task(label, total=total)
            bar.update(tasks[label], completed=done, total=total)

        yield update


def fail(error: LayupError) -> None:
    console.print(f"[bold red]layup:[/] {error.line()}", highlight=False, soft_wrap=True)
    raise typer.Exit(error.exit_code)


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn layup's own errors into one line and an exit code; anything else is a bug and keeps its traceback."""
    try:
        yield
    except LayupError as error:
        fail(error)
    except KeyboardInterrupt:
        console.print("[bold red]layup:[/] interrupted; this stage wrote nothing")
        raise typer.Exit(130)


@app.command()
def parse(
    plybook: Path = typer.Argument(..., help="CATIA composites XML export"),
    out: Optional[Path] = typer.Option(None, "-o", "--out", help="run folder (default runs/<plybook stem>)"),
    materials: Optional[Path] = typer.Option(None, "--materials", help=MATERIALS_HELP),
    side: Optional[str] = typer.Option(None, "--side", help=SIDE_HELP),
) -> None:
    """Read a plybook: plies, geometry, placement order (plies.json, dependencies.json)."""
    from pipeline.stages import parse as stage

    with user_errors(), progress_bar() as progress:
        plies, deps = stage.run(plybook, out or default_run_dir(plybook), progress=progress, materials=materials,
                                side=side)
    n_edges = sum(map(sum, deps.hasse))
    console.print(f"parsed {len(plies.plies)} plies of {plies.part!r}; {n_edges} direct successions (Hasse)")
    for warning in plies.warnings:
        console.print(f"[yellow]warning:[/] {warning}", highlight=False)


@app.command()
def materials(run_dir: Path = typer.Argument(..., metavar="RUN")) -> None:
    """Show each material's resolved properties and where each came from (plybook, library, estimate)."""
    from pipeline.artifacts import PliesArtifact
    from pipeline.plybook.materials import LABELS, PROPERTIES
    from pipeline.runfiles import load_artifact

    with user_errors():
        plies = load_artifact(Path(run_dir) / "plies.json", PliesArtifact, stage_hint="layup parse")
    for material in plies.materials:
        typer.echo(f"{material.name}  ({material.source})")
        for key in PROPERTIES:
            value = getattr(material, key)
            shown = "unknown" if value is None else (f"{value:g}" if isinstance(value, float) else str(value))
            mark = " *" if key in material.estimated else ""
            typer.echo(f"  {LABELS[key]:20s} {shown:>12s}{mark}  {material.sources.get(key, '—')}")
    if any(m.estimated for m in plies.materials):
        typer.echo("* estimated: state it in the plybook or a --materials library to replace the estimate")


@app.command()
def assign(
    run_dir: Path = typer.Argument(..., metavar="RUN"),
    cell: Optional[Path] = typer.Option(None, "--cell", help="cell file (default cells/default.yaml)"),
) -> None:
    """Choose grippers and robot teams for every ply and check they reach (assignment.json)."""
    from pipeline.stages import assign as stage

    with user_errors(), progress_bar() as progress:
        result = stage.run(run_dir, cell=cell, progress=progress)
    options = sum(len(p.options) for p in result.plies)
    console.print(f"assigned {len(result.plies)} plies in cell {result.cell.name!r}: {options} options")
    for warning in result.warnings:
        console.print(f"[yellow]warning:[/] {warning}", highlight=False)


@app.command()
def plan(
    run_dir: Path = typer.Argument(..., metavar="RUN"),
    approach: Approach = typer.Option("parallel", "--approach", "-a"),
    planner: Optional[str] = typer.Option(None, "--planner", help="engine (see `layup planners`)"),
    time_limit: float = typer.Option(60.0, "--time-limit", help="seconds per planner call"),
    durations: Durations = typer.Option(Durations.abstract, "--durations"),
    compare: bool = typer.Option(False, "--compare", help="also run every other approach (plans/, comparison.json)"),
    clearance: Optional[float] = typer.Option(None, "--clearance", help=CLEARANCE_HELP),
) -> None:
    """Schedule the lay-up for the robot team (plan.json, pddl/, conflicts.json)."""
    from pipeline.stages import plan as stage

    with user_errors(), progress_bar() as progress:
        result = stage.run(
            run_dir,
            approach=approach.value,
            planner=planner,
            time_limit=time_limit,
            durations=durations.value,
            compare=compare,
            clearance=clearance,
            progress=progress,
        )
    bound = "" if result.lower_bound is None else f", lower bound {result.lower_bound:g}"
    console.print(
        f"{result.approach} ({result.planner}): {result.status}, makespan {result.makespan:g} {result.time_unit}"
        f"{bound}, solved in {result.solve_seconds:.2f} s"
    )
    free = result.unconstrained_optimum
    console.print(f"robots kept {result.clearance_mm:g} mm apart ({result.conflicts} conflicts); unconstrained"
                  f" optimum {free.makespan:g} {result.time_unit}", highlight=False)



@app.command()
def planners() -> None:
    """List the planning engines installed here and the approaches each serves."""
    from pipeline.planning.engines import installed_engines

    for engine in installed_engines():
        state = "ok" if engine.available else f"missing: {engine.missing}"
        typer.echo(f"{engine.name:14s} {', '.join(engine.approaches):32s} {state}")


@app.command()
def simulate(
    run_dir: Path = typer.Argument(..., metavar="RUN"),
    video: bool = typer.Option(True, "--video/--no-video"),
    camera: Camera = typer.Option(Camera.overview, "--camera"),
    time_lapse: Optional[float] = typer.Option(None, "--time-lapse", help="process seconds per video second"),
    max_plies: Optional[int] = typer.Option(None, "--max-plies", help="simulate only the first N plies placed"),
) -> None:
    """Play the plan in PyBullet with particle fabric (simulation.json, layup.mp4)."""
    from pipeline.stages import simulate as stage

    with user_errors(), progress_bar() as progress:
        result = stage.run(
            run_dir, video=video, camera=camera.value, time_lapse=time_lapse, max_plies=max_plies, progress=progress
        )
    worst = result.worst("placement")
    console.print(
        f"simulated {len(result.plies)} plies, {result.process_seconds:.0f} s of process in {result.wall_seconds:.0f} s;"
        f" {len(result.collisions)} collisions; worst placement error "
        f"{0.0 if worst is None else worst.placed.max:.1f} mm"
    )
    typer.echo(result.verdict.line())


@app.command()
def report(run_dir: Path = typer.Argument(..., metavar="RUN")) -> None:
    """Write the review page (report.html) from every artifact present."""
    from pipeline.stages import report as stage

    with user_errors():
        page = stage.run(run_dir)
    console.print(f"report: {page}")


@app.command()
def run(
    plybook: Optional[Path] = typer.Argument(None, help="plybook (default: the bundled sample)"),
    cell: Optional[Path] = typer.Option(None, "--cell"),
    materials: Optional[Path] = typer.Option(None, "--materials", help=MATERIALS_HELP),
    side: Optional[str] = typer.Option(None, "--side", help=SIDE_HELP),
    out: Optional[Path] = typer.Option(None, "-o", "--out", help="run folder (default runs/<plybook stem>)"),
    approach: Approach = typer.Option("parallel", "--approach", "-a", help="the plan that is simulated"),
    planner: Optional[str] = typer.Option(None, "--planner"),
    time_limit: float = typer.Option(60.0, "--time-limit"),
    durations: Durations = typer.Option(Durations.abstract, "--durations"),
    compare: bool = typer.Option(True, "--compare/--no-compare", help="run every approach for the comparison"),
    clearance: Optional[float] = typer.Option(None, "--clearance", help=CLEARANCE_HELP),
    video: bool = typer.Option(True, "--video/--no-video"),
    camera: Camera = typer.Option(Camera.overview, "--camera"),
    time_lapse: Optional[float] = typer.Option(None, "--time-lapse"),
    max_plies: Optional[int] = typer.Option(None, "--max-plies"),
    force: bool = typer.Option(False, "--force", help="rerun every stage even when its inputs are unchanged"),
    check: bool = typer.Option(False, "--check", help="exit 3 when the simulation's verdict is failed (for CI gates)"),
) -> None:
    """Parse, assign, plan, simulate and report, skipping stages whose inputs are unchanged."""
    from pipeline.stages import whole

    plybook = plybook or resources.sample_plybook()
    run_dir = out or default_run_dir(plybook)
    with user_errors(), progress_bar() as progress:
        summary = whole.run(
            plybook,
            run_dir,
            cell=cell,
            materials=materials,
            side=side,
            approach=approach.value,
            planner=planner,
            time_limit=time_limit,
            durations=durations.value,
            compare=compare,
            clearance=clearance,
            video=video,
            camera=camera.value,
            time_lapse=time_lapse,
            max_plies=max_plies,
            force=force,
            progress=progress,
            say=lambda line: console.print(line, highlight=False),
        )
    for line in summary:
        typer.echo(line)
    if check:
        from pipeline.artifacts import SimulationArtifact

        verdict = SimulationArtifact.model_validate_json((Path(run_dir) / "simulation.json").read_bytes()).verdict
        if verdict is None or verdict.status != "ok":
            console.print("[bold red]layup:[/] --check: the simulation's verdict is failed")
            raise typer.Exit(3)


@app.command()
def sweep(
    study: Path = typer.Argument(..., help="study file (YAML): plybooks, cells, approaches, options"),
    out: Optional[Path] = typer.Option(None, "-o", "--out", help="study folder (default studies/<study stem>)"),
    address: Optional[str] = typer.Option(None, "--address",
                                          help="join this Ray cluster (default: start a local one, a CPU per core)"),
    workers: Optional[int] = typer.Option(None, "--workers", min=1,
                                          help="points run at once at most (default: the CPUs Ray sees)"),
    force: bool = typer.Option(False, "--force", help="run every point and every stage again, even when current"),
) -> None:
    """Run a study: every point (plybook × cell × approach × options) a run folder, on Ray (sweep.json, sweep.html)."""
    from collections import Counter

    from pipeline.stages import sweep as stage

    folder = out or stage.default_folder(study)
    with user_errors(), progress_bar() as progress:
        result = stage.run(study, folder, address=address, workers=workers, force=force, progress=progress,
                           say=lambda line: console.print(line, highlight=False))
    exits = Counter(p.exit_status for p in result.points)
    verdicts = Counter(p.verdict.status for p in result.points if p.verdict)
    skipped = sum(p.skipped for p in result.points)
    typer.echo(f"study {result.status}: {len(result.points)} of {result.planned} points"
               f"{f' ({skipped} current, skipped)' if skipped else ''} in {result.wall_seconds:.1f} s;"
               f" exit statuses {dict(sorted(exits.items()))}; verdicts {dict(sorted(verdicts.items()))}")
    typer.echo(f"sweep: {Path(folder) / stage.SWEEP_JSON}, {Path(folder) / stage.SWEEP_HTML}")
    if result.status == "interrupted":
        raise typer.Exit(130)


def main() -> None:
    app()


if __name__ == "__main__":
    sys.exit(main())
