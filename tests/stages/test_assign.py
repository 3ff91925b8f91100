"""`layup assign RUN`: writes assignment.json from plies.json and a cell; exit 3 (nothing written) when a ply has no option."""

from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from factories import cells as factories
from pipeline import resources
from pipeline.artifacts import AssignmentArtifact
from pipeline.cell.model import DEFAULT_CELL
from pipeline.cli import app
from pipeline.errors import BadInput, Infeasible
from pipeline.runfiles import dump_artifact, sha256_file
from pipeline.stages import assign




def write_plies(run_dir: Path, plies) -> Path:
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / "plies.json"
    path.write_text(dump_artifact(plies))
    return path


def test_stage_writes_the_assignment_with_inputs_and_params(tmp_path):
    run_dir = tmp_path / "run"
    plies_path = write_plies(run_dir, factories.make_plies([factories.rectangle(250, 1200), factories.rectangle(1500, 1800)]))
    artifact = assign.run(run_dir)
    on_disk = AssignmentArtifact.model_validate_json((run_dir / "assignment.json").read_bytes())
    assert on_disk == artifact
    # the shipped cell is named independently of where layup is installed
    assert artifact.params == {"cell": "bundled:cells/default.yaml"} and artifact.cell.path == "bundled:cells/default.yaml"
    recorded = {ref.path: ref.sha256 for ref in artifact.inputs}
    assert recorded["plies.json"] == sha256_file(plies_path)
    for name in ("cells/default.yaml", "cells/grippers.yaml", "cells/urdf/kr210_linear.urdf"):
        assert recorded[f"bundled:{name}"] == sha256_file(resources.bundled(name))
    assert artifact.cell.name == "two-robot track cell" and artifact.cell.sha256 == sha256_file(DEFAULT_CELL)
    assert artifact.robots == ["rob1", "rob2"]
    assert artifact.part_pose is not None and artifact.mold.kind == "cylinder"
    # a single robot each; the team's rims along the mold axis first, then across it (both rehearsed)
    assert [[o.id for o in p.options] for p in artifact.plies] == [["rob1", "rob2"], ["rob1+rob2", "rob1+rob2:across"]]
    assert [[o.rehearsal is not None for o in p.options] for p in artifact.plies] == [[False, False], [True, True]]


def test_infeasible_plies_exit_3_naming_each_and_write_nothing(tmp_path):
    run_dir = tmp_path / "run"
    plies = factories.make_plies(
        [factories.rectangle(250, 1200), factories.rectangle(300, 900), factories.rectangle(300, 800)],
        materials=(factories.NCF, factories.OPEN_UD),
        material_of={1: "UD-OPEN"},
        curvature_of={2: "double"},
    )
    write_plies(run_dir, plies)
    (run_dir / "assignment.json").write_text("{}")  # a stale one from an earlier run
    with pytest.raises(Infeasible) as error:
        assign.run(run_dir)
    message = str(error.value)
    assert "2 of 3 plies" in message and "'P2': " in message and "'P3': doubly curved" in message
    assert "'P1'" not in message
    assert error.value.exit_code == 3
    assert not (run_dir / "assignment.json").exists()
    assert not [p for p in run_dir.iterdir() if p.name.startswith(".staging")]


def test_cli_refuses_a_cell_file_with_a_wrong_field_exit_2(tmp_path):
    run_dir = tmp_path / "run"
    write_plies(run_dir, factories.make_plies([factories.rectangle(250, 1200)]))
    data = yaml.safe_load(DEFAULT_CELL.read_text())
    data["approach_mm"] = -5
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(data))
    result = CliRunner().invoke(app, ["assign", str(run_dir), "--cell", str(bad)])
    assert result.exit_code == 2
    assert "field approach_mm" in result.output
    assert "Traceback" not in result.output
    assert not (run_dir / "assignment.json").exists()


def test_cli_exit_3_for_an_infeasible_ply(tmp_path):
    run_dir = tmp_path / "run"
    write_plies(run_dir, factories.make_plies([factories.rectangle(300, 900)], curvature_of={0: "double"}))
    result = CliRunner().invoke(app, ["assign", str(run_dir)])
    assert result.exit_code == 3
    assert "doubly curved" in result.output


def test_three_robot_cell_assigns_with_every_pair_as_a_team(tmp_path):
    run_dir = tmp_path / "run"
    write_plies(run_dir, factories.make_plies([factories.rectangle(250, 1200), factories.rectangle(1500, 1800)]))
    artifact = assign.run(run_dir, cell=DEFAULT_CELL.parent / "three_robot.yaml")
    assert artifact.robots == ["rob1", "rob2", "rob3"]
    assert [o.id for o in artifact.plies[0].options] == ["rob1", "rob2", "rob3"]
    along = [o.id for o in artifact.plies[1].options if o.layout == "rims along the mold axis"]
    assert along == ["rob1+rob2", "rob1+rob3", "rob2+rob3"]


def test_missing_plies_json_names_the_stage_to_run(tmp_path):
    with pytest.raises(BadInput, match="layup parse"):
        assign.run(tmp_path / "empty")
