"""The whole pipeline, simulation included, on generated plybooks: the distribution of verdicts.

    .venv/bin/python bench/bench_corpus.py [--parts 20] [--seed0 3000] [--plies 5 20] [--out bench/out/corpus]
                                           [--max-slope DEG] [--min-radius MM] [--max-across MM]
                                           [--workers N] [--address ADDR] [--resume]

Parts from tests/factories/generator.py (flat, concave and convex tools of radius 0.8–5 m, axes
in any direction, both dialects, file-only materials, slivers), written with a study file into the
output folder and run as one study, ``layup sweep`` (optimal plan, no video, no comparison, default
cell; every point run again unless ``--resume``), on a local Ray with one worker per core unless
``--workers`` or ``--address`` say otherwise. Prints one row per part and the distribution: exit
statuses, verdicts and their reasons, placement error, strain, slide, collisions (robot–robot
episodes and the closest approach), the makespan against the unconstrained optimum, the conflict
measurement's time and wall time, read from sweep.json and each point's run folder; writes
``summary.json`` into the output folder.

``--max-slope`` bounds the plies' wall slope (default 40°, the generator's); ``--min-radius``
keeps only parts whose tool is flat or a cylinder of at least that radius, drawing further seeds
until ``--parts`` are found: issue 12's targets hold for radii ≥ 1200 mm and slopes ≤ 35°.
``--max-across`` keeps only parts whose plies span at most that much across the mold axis
(`across_mm`): the default cell's robots stand on tracks either side of the mold, and a wider
mold is refused at plan (their arms would enter it; about 2 m fits).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

import numpy as np  # noqa: E402
from factories.generator import corpus  # noqa: E402

from pipeline.artifacts import SimulationArtifact, SweepArtifact  # noqa: E402
from pipeline.geometry.rectangle import min_area_rectangle  # noqa: E402
from pipeline.study.point import FAULT_FILE  # noqa: E402

OPTIONS = {"compare": False, "video": False, "time_limit": 10}
"""The run options of every point (as `layup run --no-video --no-compare --time-limit 10`)."""


def write_study(parts, out: Path, options: dict = OPTIONS, approach: str = "optimal") -> Path:
    """Each part as ``out/plybooks/<label>/<label>.xml`` (its Collada files beside it) and the study
    file ``out/study.yaml`` that lists them; return the study file."""
    for part in parts:
        folder = out / "plybooks" / part.label
        for relative, data in part.collada.items():
            (folder / relative).parent.mkdir(parents=True, exist_ok=True)
            (folder / relative).write_bytes(data)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{part.label}.xml").write_bytes(part.xml)
    study = out / "study.yaml"
    study.write_text(json.dumps({"plybooks": ["plybooks/*/*.xml"], "approaches": [approach], "options": options},
                                indent=1) + "\n")   # JSON is YAML
    return study


def sweep(study: Path, folder: Path, *extra: str) -> SweepArtifact:
    """``layup sweep STUDY -o FOLDER EXTRA…`` as a user runs it (its progress on this terminal); its sweep.json."""
    done = subprocess.run([sys.executable, "-m", "pipeline.cli", "sweep", str(study), "-o", str(folder), *extra],
                          cwd=ROOT)
    if done.returncode != 0:
        raise SystemExit(f"layup sweep exited {done.returncode}")
    return SweepArtifact.model_validate_json((folder / "sweep.json").read_bytes())


def row_of(point, folder: Path, plies: dict[str, int]) -> dict:
    """The bench's row of a point: sweep.json's figures and the per-ply ones of its run folder."""
    label = Path(point.plybook).stem
    run_dir = folder / point.run
    row = {"part": label, "plies": plies[label], "exit": point.exit_status, "wall_s": round(point.wall_seconds, 1),
           "traceback": point.exit_status == 1 and (run_dir / FAULT_FILE).is_file(),
           "last_line": (point.reason or (point.verdict.line() if point.verdict else ""))[:200]}
    sim_path = run_dir / "simulation.json"
    if point.exit_status == 0 and sim_path.is_file():
        sim = SimulationArtifact.model_validate_json(sim_path.read_bytes())
        row.update(verdict=sim.verdict.status, reasons=[r.kind for r in sim.verdict.reasons],
                   placement_mean_mm=[p.placed.mean for p in sim.plies],
                   placement_max_mm=[p.placed.max for p in sim.plies],
                   strain=[p.max_strain for p in sim.plies], slide_mm=[p.slide_mm for p in sim.plies],
                   robot_collisions=point.collisions, min_robot_distance_mm=point.min_robot_distance_mm,
                   obstacle_collisions=sum(any(b in ("mold", "table", "floor") for b in c.bodies)
                                           for c in sim.collisions),
                   collision_episodes=len(sim.collisions), process_s=sim.process_seconds)
        conflicts = json.loads((run_dir / "conflicts.json").read_text())
        row.update(makespan=point.makespan, unconstrained=point.unconstrained_optimum,
                   conflicts_s=conflicts["seconds"], unsafe_left_out=len(conflicts["unsafe"]))
    return row


def _quantiles(values) -> str:
    values = np.asarray([v for v in values if v is not None], float)
    if not len(values):
        return "—"
    q = np.quantile(values, [0.5, 0.9, 1.0])
    return f"median {q[0]:.2f}, p90 {q[1]:.2f}, max {q[2]:.2f}"


def across_mm(part) -> float:
    """How far the part's plies reach across the axis the cell lays the mold along (mm): a
    cylinder's arc across its axis, a plane's shorter side of the plies' least rectangle (the
    auto placement lays the longer along the tracks)."""
    st = part.surface.st(np.concatenate([p.nodes_3d for p in part.plies]))
    if part.surface.kind == "cylinder":
        return float(np.ptp(st[:, 0]))
    return float(min_area_rectangle(st).size[1])


def select(count: int, seed0: int, min_radius_mm: float, max_across_mm: float = np.inf, **fixed) -> list:
    """``count`` parts of `corpus` (seeds from ``seed0``) whose tool is flat or curved at a radius of
    at least ``min_radius_mm`` and whose plies span at most ``max_across_mm`` (`across_mm`); other
    seeds are passed over."""
    parts, start = [], seed0
    while len(parts) < count:
        batch = list(corpus(count, start, **fixed))
        parts += [p for p in batch if (p.surface.kind != "cylinder" or p.surface.radius >= min_radius_mm)
                  and across_mm(p) <= max_across_mm]
        start += count
    return parts[:count]


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--parts", type=int, default=20)
    parser.add_argument("--seed0", type=int, default=3000)
    parser.add_argument("--plies", type=int, nargs=2, default=(5, 20), metavar=("LO", "HI"))
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "corpus")
    parser.add_argument("--workers", type=int, help="points at once (default: one per core)")
    parser.add_argument("--address", help="a Ray cluster to join (default: a local instance)")
    parser.add_argument("--resume", action="store_true", help="keep the points that are current (default: run all)")
    parser.add_argument("--max-slope", type=float, default=40.0, help="the plies' wall slope at most, degrees")
    parser.add_argument("--min-radius", type=float, default=0.0, help="a curved tool's radius at least, mm")
    parser.add_argument("--max-across", type=float, default=np.inf, help="the plies' span across the mold axis at most, mm")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    parts = select(args.parts, args.seed0, args.min_radius, args.max_across, n_plies=tuple(args.plies),
                   max_slope_deg=args.max_slope)
    study = write_study(parts, args.out)
    extra = [*(["--workers", str(args.workers)] if args.workers else []),
             *(["--address", args.address] if args.address else []), *([] if args.resume else ["--force"])]
    folder = args.out / "study"
    result = sweep(study, folder, *extra)
    plies = {part.label: len(part.plies) for part in parts}
    rows = [row_of(point, folder, plies) for point in result.points]

    print(f"\n{'part':44} {'plies':>5} {'exit':>4} {'wall s':>7}  verdict / reason")
    for row in rows:
        what = row.get("verdict") or row["last_line"][:60]
        if row.get("reasons"):
            what += " (" + ", ".join(f"{k} {n}" for k, n in Counter(row["reasons"]).items()) + ")"
        print(f"{row['part']:44} {row['plies']:5d} {row['exit']:4d} {row['wall_s']:7.1f}  {what}")
    simulated = [r for r in rows if "verdict" in r]
    print(f"\n{len(rows)} parts: exit statuses {dict(Counter(r['exit'] for r in rows))}; "
          f"tracebacks {sum(r['traceback'] for r in rows)}")
    print(f"verdicts of the {len(simulated)} simulated: {dict(Counter(r['verdict'] for r in simulated))}")
    print(f"reasons (plies or runs): {dict(Counter(k for r in simulated for k in r['reasons']))}")
    every = lambda key: [v for r in simulated for v in r[key]]  # noqa: E731
    print(f"placement error mean mm per ply: {_quantiles(every('placement_mean_mm'))}")
    print(f"placement error max mm per ply: {_quantiles(every('placement_max_mm'))}")
    print(f"strain per ply: {_quantiles(every('strain'))}")
    print(f"slide mm per ply: {_quantiles(every('slide_mm'))}")
    print(f"runs with robot-robot collisions: {sum(r['robot_collisions'] > 0 for r in simulated)}; "
          f"robot-robot episodes per run: {_quantiles([r['robot_collisions'] for r in simulated])}; "
          f"collision episodes (any bodies) per run: {_quantiles([r['collision_episodes'] for r in simulated])}")
    print(f"closest robot-robot approach mm per run: {_quantiles([r['min_robot_distance_mm'] for r in simulated])}")
    print(f"runs with a robot in the mold, table or floor: {sum(r['obstacle_collisions'] > 0 for r in simulated)}")
    print(f"makespan over the unconstrained optimum per run: "
          f"{_quantiles([r['makespan'] / r['unconstrained'] for r in simulated if r.get('unconstrained')])}; "
          f"conflict measurement s: {_quantiles([r['conflicts_s'] for r in simulated])}; "
          f"options left out as unsafe per run: {_quantiles([r['unsafe_left_out'] for r in simulated])}")
    print(f"wall s per part: {_quantiles([r['wall_s'] for r in rows])}; the study: {result.wall_seconds:.1f} s on "
          f"{result.engine.workers or 0} workers (Ray started in {result.engine.start_seconds or 0:.1f} s)")
    (args.out / "summary.json").write_text(json.dumps(rows, indent=1))
    return 1 if any(r["traceback"] or r["exit"] not in (0, 3) for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
