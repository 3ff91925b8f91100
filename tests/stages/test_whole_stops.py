"""`layup run` that stops early still writes the review page of what it has, saying where and why."""

import lxml.html
from factories.plybooks import dialect_b, grid_ply, two_plies, write
from typer.testing import CliRunner

from pipeline.cli import app


def _page(run_dir):
    return lxml.html.fromstring((run_dir / "report.html").read_text())


def test_a_refused_plybook_gets_a_page_with_the_reason(tmp_path):
    book = tmp_path / "broken.xml"
    book.write_text('<CATIA_V5_CPD_Composites_Data_Model VERSION="1.0"><Part NAME="x"/></CATIA_V5_CPD_Composites_Data_Model>')
    result = CliRunner().invoke(app, ["run", str(book), "-o", str(tmp_path / "run"), "--no-video", "--no-compare"])
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert not (tmp_path / "run" / "plies.json").exists()
    verdict = _page(tmp_path / "run").get_element_by_id("verdict")
    assert "Stopped at parse (exit 2)" in verdict.text_content() and "holds no Ply element" in verdict.text_content()


def test_infeasible_plies_are_named_and_drawn_on_the_mold_map(tmp_path):
    # a 9 m ply: no gripper of the default cell (nor its table) takes it; the small one is fine
    plies = [grid_ply("Small", 300, 400), grid_ply("Huge", 3000, 9000, center=(0, 0), nu=9, nv=7)]
    book = write(tmp_path, dialect_b(plies))
    result = CliRunner().invoke(app, ["run", str(book), "-o", str(tmp_path / "run"), "--no-video", "--no-compare"])
    assert result.exit_code == 3, result.output
    assert "'Huge'" in result.output and not (tmp_path / "run" / "assignment.json").exists()
    page = _page(tmp_path / "run")
    banner = page.get_element_by_id("verdict").text_content()
    assert "Stopped at assign (exit 3)" in banner and "Huge" in banner and "Small:" not in banner
    (drawn,) = page.xpath('//svg[@class="moldmap"]//g[@data-ply="Huge"]')
    assert "infeasible" in drawn.get("class") and "INFEASIBLE" in drawn.findtext("title")
    assert "infeasible" not in page.xpath('//svg[@class="moldmap"]//g[@data-ply="Small"]')[0].get("class")


def test_the_page_of_a_stopped_run_is_replaced_once_the_run_goes_through(tmp_path):
    book = write(tmp_path, dialect_b(two_plies()))
    run_dir = tmp_path / "run"
    result = CliRunner().invoke(app, ["run", str(book), "-o", str(run_dir), "--no-video", "--no-compare",
                                      "--approach", "optimal", "--max-plies", "1"])
    assert result.exit_code == 0, result.output
    assert "Stopped" not in (run_dir / "report.html").read_text()
