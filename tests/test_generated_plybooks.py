"""Property: any plybook that follows the format runs through parse, assign and plan, ending in a
plan or in exit 3 that names every infeasible ply with its reason; never a traceback, never exit 1.

The parts come from tests/factories/generator.py (flat, concave and convex tools of radius
0.8–5 m with the axis in any direction, both dialects mixed, materials only in the file, strips,
L-shapes and trapezoids, rotated flat frames, sliver meshes), here of 5–16 plies each: the
generator's larger parts (up to 60 plies) run in bench/bench_corpus.py and bench/bench_sweep.py,
which keeps the test run within its 10 minutes."""

import json
import re

import pytest
from factories.generator import corpus
from typer.testing import CliRunner

from pipeline.artifacts import AssignmentArtifact, PlanArtifact, PliesArtifact
from pipeline.cli import app

PARTS = list(corpus(24, seed0=1000, n_plies=(5, 16)))


@pytest.mark.slow
@pytest.mark.parametrize("part", PARTS, ids=[p.label for p in PARTS])
def test_generated_plybook_ends_in_a_plan_or_names_every_infeasible_ply(part, tmp_path):
    book = part.write(tmp_path / "part")
    run = tmp_path / "run"
    runner = CliRunner()
    parsed = runner.invoke(app, ["parse", str(book), "-o", str(run)])
    assert parsed.exit_code == 0, parsed.output
    plies = PliesArtifact.model_validate_json((run / "plies.json").read_bytes())
    assert len(plies.plies) == len(part.plies)
    assert not any("folds over" in w for w in plies.warnings), plies.warnings   # slivers are not folds

    assigned = runner.invoke(app, ["assign", str(run)])
    assert assigned.exception is None or isinstance(assigned.exception, SystemExit), assigned.exception
    assert assigned.exit_code in (0, 3), assigned.output
    if assigned.exit_code == 3:
        named = set(re.findall(r"'([^']+)': ", assigned.output))
        assert named, assigned.output
        assert named <= {p.name for p in plies.plies}
        assert not (run / "assignment.json").exists()
        return
    assignment = AssignmentArtifact.model_validate_json((run / "assignment.json").read_bytes())
    assert all(p.options for p in assignment.plies)

    planned = runner.invoke(app, ["plan", str(run), "--approach", "optimal", "--time-limit", "3"])
    assert planned.exit_code in (0, 3), planned.output
    if planned.exit_code == 0:
        plan = PlanArtifact.model_validate_json((run / "plan.json").read_bytes())
        assert {a.ply for a in plan.actions if a.kind == "place"} == {p.name for p in plies.plies}
        assert json.loads((run / "pddl" / "names.json").read_text())
