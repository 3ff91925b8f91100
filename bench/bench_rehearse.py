"""The assignment's rehearsal of grip layouts: its time per ply, and its choices against the full cloth.

    .venv/bin/python bench/bench_rehearse.py [--parts 8] [--seed0 7000] [--plies 5 12] [--no-full]

On the bundled sample and on ``--parts`` generated plybooks (tests/factories/generator.py: flat,
concave and convex tools of radius >= 1200 mm, slopes <= 35 degrees, as issue 12's targets are
stated), each parsed into a temporary folder and assigned in the default cell with every call of
`pipeline.physics.grasps.rehearse_option` timed (the assignment runs a ply's layouts in threads,
one per core: a ply's seconds run from its first layout's start to its last one's end). Per ply:
the rehearsal's seconds and how many layouts it compared; per layout its own. Then, unless ``--no-full``, every rehearsed layout again
on the simulation's cloth (`grasps.FULL`: 60 mm, 1/2400 s substeps, the motion the same): whether
the full model finds the same (tear-away, fold: `FOLD_TRIANGLES`, or neither), and whether of a
ply's layouts it puts first the one the coarse model does. Prints the figures and writes
``bench/out/rehearse/summary.json``. The target: <= 1 s of rehearsal per ply on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from bench_corpus import select  # noqa: E402

from pipeline import resources  # noqa: E402
from pipeline.artifacts import PliesArtifact  # noqa: E402
from pipeline.cell.assign import LAYOUT_MARGIN, assign, rehearsal_fault  # noqa: E402
from pipeline.cell.candidates import SINGLE_LAYOUT, TEAM_LAYOUTS  # noqa: E402
from pipeline.cell.model import load_cell  # noqa: E402
from pipeline.errors import LayupError  # noqa: E402
from pipeline.physics import grasps  # noqa: E402
from pipeline.physics.fabric import warm_up  # noqa: E402
from pipeline.stages import parse  # noqa: E402


FOLD_TRIANGLES = 2
"""A rehearsal that turns at least this many triangles over has folded the ply (one alone: a corner
of the coarse mesh flicked up)."""


def kind(fault, rehearsal) -> str:
    """A rehearsal's verdict: the assignment's fault (tear-away), else fold or ok."""
    if fault is not None:
        return fault.split(" (")[0].removeprefix("it ")
    return "folds" if rehearsal.folded_triangles >= FOLD_TRIANGLES else "ok"


def rehearse_part(xml: Path, cell, full: bool) -> list[dict]:
    """Parse ``xml`` and assign it with a recording rehearsal: one row per rehearsed layout."""
    with tempfile.TemporaryDirectory() as tmp:
        try:
            parse.run(xml, Path(tmp))
        except LayupError as error:
            print(f"{xml.name}: not parsed: {error}")
            return []
        plies = PliesArtifact.model_validate_json((Path(tmp) / "plies.json").read_bytes())
    rows = []

    def recording(form, option, material, table, cell_):
        started = time.perf_counter()
        coarse = grasps.rehearse_option(form, option, material, table, cell_)
        seconds = time.perf_counter() - started
        holding = [cell_.holding_force_N(g) for g in option.grips]
        row = {"part": xml.stem, "ply": form.ply.name, "option": option.id, "layout": option.layout,
               "seconds": seconds, "start": started, "end": started + seconds, "coarse": coarse.model_dump(), "coarse_cost": coarse.cost,
               "coarse_fault": kind(rehearsal_fault(coarse, material, holding), coarse)}
        rows.append(row)
        checks.append((row, (form, option, material, table, cell_), holding))
        return coarse

    checks: list = []
    started = time.perf_counter()
    assign(plies, cell, rehearse=recording, workers=1)   # a ply at a time: its seconds are its own
    print(f"{xml.name}: assigned in {time.perf_counter() - started:.1f} s with {len(rows)} rehearsals")
    for row, call, holding in checks if full else ():   # one after the other: the timing above is the coarse one
        started = time.perf_counter()
        fine = grasps.rehearse_option(*call, grasps.FULL)
        row.update(full=fine.model_dump(), full_cost=fine.cost, full_seconds=time.perf_counter() - started,
                   full_fault=kind(rehearsal_fault(fine, call[2], holding), fine))
    return rows


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--parts", type=int, default=8)
    parser.add_argument("--seed0", type=int, default=7000)
    parser.add_argument("--plies", type=int, nargs=2, default=(5, 12), metavar=("LO", "HI"))
    parser.add_argument("--no-full", action="store_true", help="leave out the full cloth's check")
    args = parser.parse_args(argv)
    out = ROOT / "bench" / "out" / "rehearse"
    out.mkdir(parents=True, exist_ok=True)
    cell = load_cell(resources.default_cell())
    warm_up()   # numba's compile, not timed
    xmls = [ROOT / "data" / "fuselage_section.xml"]
    with tempfile.TemporaryDirectory() as tmp:
        for part in select(args.parts, args.seed0, 1200.0, n_plies=tuple(args.plies), max_slope_deg=35.0):
            xmls.append(part.write(Path(tmp) / part.label))
        rows = [row for xml in xmls for row in rehearse_part(xml, cell, not args.no_full)]

    per_ply = defaultdict(list)
    for row in rows:
        per_ply[(row["part"], row["ply"])].append(row)
    # a ply's layouts run side by side: its time is from the first one's start to the last one's end
    seconds = np.array([max(r["end"] for r in group) - min(r["start"] for r in group) for group in per_ply.values()])
    layouts = np.array([len(group) for group in per_ply.values()])
    print(f"\n{len(xmls)} plybooks, {len(per_ply)} plies rehearsed, {len(rows)} layouts")
    print(f"rehearsal per ply: mean {seconds.mean():.2f} s, p90 {np.quantile(seconds, 0.9):.2f} s, "
          f"max {seconds.max():.2f} s (target <= 1 s); layouts per ply: mean {layouts.mean():.1f}, max {layouts.max()}; "
          f"per layout: mean {np.mean([r['seconds'] for r in rows]):.2f} s")
    print(f"coarse verdicts: {dict(sorted(_count(r['coarse_fault'] for r in rows).items()))}")
    if not args.no_full:
        agree = sum(r["coarse_fault"] == r["full_fault"] for r in rows)
        print(f"full-cloth verdicts: {dict(sorted(_count(r['full_fault'] for r in rows).items()))}; "
              f"the same verdict on {agree} of {len(rows)} layouts")
        for r in rows:
            if r["coarse_fault"] != r["full_fault"]:
                print(f"  {r['part']} {r['ply']} {r['option']} ({r['layout']}): coarse {r['coarse_fault']}, "
                      f"full {r['full_fault']}")
        choices = [g for g in per_ply.values() if len(g) > 1]   # a ply with layouts to choose from
        same = sum(chosen(group, "coarse")["layout"] == chosen(group, "full")["layout"] for group in choices)
        print(f"plies with a choice of layouts: {len(choices)}; the full cloth makes the coarse model's choice "
              f"on {same}")
        print(f"full cloth per layout: mean {np.mean([r['full_seconds'] for r in rows]):.2f} s")
    (out / "summary.json").write_text(json.dumps(rows, indent=1))
    return 0


PREFERENCE = [SINGLE_LAYOUT, TEAM_LAYOUTS[False], TEAM_LAYOUTS[True]]
"""The order in which the assignment lists a ply's layouts (those with a second bar, and the spares, after them)."""


def chosen(group: list[dict], model: str) -> dict:
    """The layout a model's figures put first among a ply's rows, by the assignment's rule: of those
    that do not tear (all, when every one does), the first unless a later one is cheaper by
    `LAYOUT_MARGIN`."""
    group = sorted(group, key=lambda r: (PREFERENCE.index(r["layout"]) if r["layout"] in PREFERENCE
                                         else len(PREFERENCE), r["option"]))  # rehearsed in threads: any order
    ok = [r for r in group if r[f"{model}_fault"] != "tears away"] or group
    best = ok[0]
    for row in ok[1:]:
        if row[f"{model}_cost"] < best[f"{model}_cost"] - LAYOUT_MARGIN:
            best = row
    return best


def _count(values) -> dict:
    counts: dict = defaultdict(int)
    for v in values:
        counts[v] += 1
    return dict(counts)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
