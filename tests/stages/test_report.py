"""`layup report RUN`: reads every artifact present through its model, refuses stale ones, writes report.html."""

import json

import lxml.html
import pytest
from typer.testing import CliRunner

from factories import reports as factories
from pipeline.cli import app
from pipeline.errors import BadInput, StaleInput
from pipeline.runfiles import sha256_file
from pipeline.stages import report




def test_full_run_writes_the_page_naming_its_sources(tmp_path):
    run_dir = factories.write_run(tmp_path / "run")
    page = report.run(run_dir)
    assert page == run_dir / "report.html" and page.is_file()
    doc = lxml.html.document_fromstring(page.read_text())
    listed = {row.xpath("./td")[0].text_content(): row.xpath(".//code/@title")[-1]
              for row in doc.xpath('//table[@class="sources"]/tbody/tr')}
    expected = ["plies.json", "dependencies.json", "assignment.json", "plan.json", "comparison.json",
                "plans/parallel.json", "plans/traditional.json", "simulation.json", "layup.mp4"]
    assert sorted(listed) == sorted(expected)
    for name, digest in listed.items():
        assert digest == sha256_file(run_dir / name)
    assert doc.xpath("//video/@src") == ["layup.mp4"]
    assert len(doc.xpath('//section[@id="schedule"]//details//svg[@class="gantt"]')) == 1  # traditional
    assert not list(run_dir.glob(".staging-*"))  # no temporary folder left


def test_plies_only(tmp_path):
    run_dir = factories.write_run(tmp_path / "run", upto="parse")
    (run_dir / "dependencies.json").unlink()
    text = report.run(run_dir).read_text()
    assert "not planned yet" in text and "not simulated yet" in text and "no dependencies.json" in text


def test_without_plies_json_is_bad_input(tmp_path):
    with pytest.raises(BadInput, match=r"plies\.json: not found; run `layup parse"):
        report.run(tmp_path)
    assert not (tmp_path / "report.html").exists()


def test_stale_artifact_is_refused(tmp_path):
    run_dir = factories.write_run(tmp_path / "run")
    plan = json.loads((run_dir / "plan.json").read_text())
    plan["makespan"] = 99.0
    (run_dir / "plan.json").write_text(json.dumps(plan))  # simulation.json was made from the old plan.json
    with pytest.raises(StaleInput, match=r"simulation\.json: made from plan\.json, which has changed"):
        report.run(run_dir)


def test_stale_plan_in_plans_folder_is_refused(tmp_path):
    run_dir = factories.write_run(tmp_path / "run")
    (run_dir / "assignment.json").write_text((run_dir / "assignment.json").read_text() + " ")
    with pytest.raises(StaleInput, match="assignment.json"):
        report.run(run_dir)


def test_cli_exit_codes(tmp_path):
    runner = CliRunner()
    run_dir = factories.write_run(tmp_path / "run", hostile=True)
    done = runner.invoke(app, ["report", str(run_dir)])
    assert done.exit_code == 0, done.output
    assert factories.HOSTILE not in (run_dir / "report.html").read_text()
    (run_dir / "plies.json").write_text("{}")
    refused = runner.invoke(app, ["report", str(run_dir)])
    assert refused.exit_code == 2
    assert "Traceback" not in refused.output


def test_a_refused_run_leaves_no_old_page_behind(tmp_path):
    run_dir = factories.write_run(tmp_path / "run")
    report.run(run_dir)
    (run_dir / "plan.json").write_text((run_dir / "plan.json").read_text() + " ")
    with pytest.raises(StaleInput):
        report.run(run_dir)
    assert not (run_dir / "report.html").exists()
    assert not list(run_dir.glob(".staging-*"))
