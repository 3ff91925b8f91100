"""Benchmark of `layup simulate` on the bundled 23-ply sample.

Runs parse → assign → plan (``--approach optimal`` by default) into ``bench/out/simulate/``, then
the simulation without and with video, each in a fresh process (so peak memory is its own,
from ``resource.getrusage``), and prints a table: process time, wall time, real-time factor,
peak memory, video frames, and the per-ply outcomes.

    .venv/bin/python bench/bench_simulate.py [--approach optimal] [--plybook data/fuselage_section.xml]

Targets (issue 5): without video ≥ 2× faster than the process time; with video ≤ 5 min;
peak memory < 2 GB.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out" / "simulate"


def child(run_dir: Path, video: bool) -> None:
    """Simulate in this process and print one JSON line of figures."""
    from pipeline.stages import simulate

    t0 = time.perf_counter()
    result = simulate.run(run_dir, video=video)
    wall = time.perf_counter() - t0
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    cpu = resource.getrusage(resource.RUSAGE_SELF)
    frames = None
    if video:
        from pipeline.physics.video import decode_info

        frames = decode_info(run_dir / result.video)[0]
    print(json.dumps({
        "process_s": result.process_seconds, "wall_s": wall, "cpu_s": cpu.ru_utime + cpu.ru_stime,
        "peak_mb": peak_mb, "frames": frames, "time_lapse": result.time_lapse,
        "collisions": len(result.collisions), "overruns": len(result.overruns),
        "plies": [p.model_dump() for p in result.plies],
    }))


def layup(*args: str) -> None:
    subprocess.run([str(ROOT / ".venv" / "bin" / "layup"), *args], check=True, cwd=ROOT)


def measure(run_dir: Path, video: bool) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", str(run_dir)] + (["--video"] if video else []),
                         capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--plybook", default=str(ROOT / "data" / "fuselage_section.xml"))
    parser.add_argument("--approach", default="optimal")
    parser.add_argument("--child", default=None)
    parser.add_argument("--video", action="store_true")
    parser.add_argument("--skip-video", action="store_true")
    args = parser.parse_args()
    if args.child:
        child(Path(args.child), args.video)
        return
    OUT.mkdir(parents=True, exist_ok=True)
    layup("parse", args.plybook, "-o", str(OUT))
    layup("assign", str(OUT))
    layup("plan", str(OUT), "--approach", args.approach)
    plan = json.loads((OUT / "plan.json").read_text())
    runs = {"no video": measure(OUT, False)}
    if not args.skip_video:
        runs["video"] = measure(OUT, True)
    print(f"\nplan: {plan['approach']} ({plan['planner']}), makespan {plan['makespan']} {plan['time_unit']}\n")
    print(f"{'run':10s} {'process s':>10s} {'wall s':>8s} {'cpu s':>7s} {'x real time':>11s} {'peak MB':>8s} "
          f"{'frames':>7s} {'lapse':>6s} {'collisions':>10s} {'overruns':>8s}")
    for name, r in runs.items():
        print(f"{name:10s} {r['process_s']:10.1f} {r['wall_s']:8.1f} {r['cpu_s']:7.1f} {r['process_s'] / r['wall_s']:11.2f} "
              f"{r['peak_mb']:8.0f} {str(r['frames'] or '-'):>7s} {str(round(r['time_lapse'], 1) if r['time_lapse'] else '-'):>6s} "
              f"{r['collisions']:10d} {r['overruns']:8d}")
    print(f"\n{'ply':10s} {'particles':>9s} {'sag mm':>7s} {'strain':>7s} {'load N':>7s} {'err mean':>8s} {'err max':>8s} "
          f"{'stacked':>8s} {'stacked':>8s} breakaway   (err: against Mesh_3D; stacked: on the plies laid under it)")
    for p in runs["no video"]["plies"]:
        on = p.get("placement_error_on_stack_mm") or p["placement_error_mm"]
        print(f"{p['name']:10s} {p['particles']:9d} {p['max_sag_mm']:7.1f} {p['max_strain']:7.4f} {p['max_gripper_load_N']:7.1f} "
              f"{p['placement_error_mm']['mean']:8.2f} {p['placement_error_mm']['max']:8.2f} {on['mean']:8.2f} {on['max']:8.2f} "
              f"{p['breakaway']}")
    base = runs["no video"]
    print(f"\ntargets: no video ≥ 2× real time: {base['process_s'] / base['wall_s']:.2f}× "
          f"({'ok' if base['process_s'] / base['wall_s'] >= 2 else 'MISSED'})", end="")
    if "video" in runs:
        v = runs["video"]
        print(f"; with video ≤ 300 s: {v['wall_s']:.0f} s ({'ok' if v['wall_s'] <= 300 else 'MISSED'})", end="")
    peak = max(r["peak_mb"] for r in runs.values())
    print(f"; peak memory < 2048 MB: {peak:.0f} MB ({'ok' if peak < 2048 else 'MISSED'})")


if __name__ == "__main__":
    main()
