"""build_instance against the cell: an option naming a robot or gripper the cell lacks is bad input."""

import pytest

from factories.sims import assignment_artifact, grip, plies_artifact
from pipeline.artifacts import DependenciesArtifact
from pipeline.cell.model import load_cell
from pipeline.cell.mold import place_mold
from pipeline.errors import BadInput
from pipeline.planning.build import build_instance


@pytest.mark.parametrize("robot, gripper, missed", [("rob9", "SV-1800", "no robot 'rob9' in the cell"),
                                                    ("rob1", "SV-9000", "no gripper 'SV-9000' in the gripper library")])
def test_kinematic_durations_name_what_the_cell_lacks(robot, gripper, missed):
    cell = load_cell()
    plies = plies_artifact({"P1": (1000.0, 300.0)})
    mold = place_mold(plies, cell.spec.mold)
    assignment = assignment_artifact(cell, mold, {"P1": [grip(cell, mold, robot, gripper, 0.0, 0.0)]})
    dependencies = DependenciesArtifact(schema="layup.dependencies/1", producer={"stage": "test", "version": "0"},
                                        inputs=[], plies=["P1"], direct=[[0]], closure=[[0]], hasse=[[0]])
    with pytest.raises(BadInput) as error:
        build_instance(assignment, dependencies, ["P1"], "kinematic", cell=cell, assignment_file="assignment.json",
                       plies=plies)
    line = error.value.line()
    assert line.startswith("assignment.json: ply 'P1': option P1-a: ") and missed in line
