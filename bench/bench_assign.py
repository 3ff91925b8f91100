"""Stage 2 timings: gripper assignment of the bundled samples, and IK per pose.

    .venv/bin/python bench/bench_assign.py [--repeat 3]

Parses each sample once into a temporary run folder (not timed), then times the
whole assign stage (load plies.json and the cell, build the robots' pinocchio
models, place the mold, options, poses, IK for every pick/drop and approach pose,
write assignment.json; best of --repeat). Every IK call inside is timed too.
Columns: infeasible plies, options (of them single-robot), single-robot options not
offered to a robot on the far side of the mold's centre line ("far"), dropped options.
Then IK on its own: random reachable TCP poses over the table and the mold, cold
(no warm start) and warm-started from a neighbour 20 mm away; FK(IK(X)) error.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipeline.cell import robot as robot_module  # noqa: E402
from pipeline.cell.model import load_cell  # noqa: E402
from pipeline.cell.robot import RobotKinematics  # noqa: E402
from pipeline.geometry.pose import pose  # noqa: E402
from pipeline.physics.fabric import clear_remesh_cache  # noqa: E402
from pipeline.stages import assign, parse  # noqa: E402

SAMPLES = [("fuselage_section.xml", "default.yaml"), ("fuselage_section.xml", "three_robot.yaml"), ("v5r18_plate.xml", "default.yaml")]


class TimedIk:
    """Wraps RobotKinematics.ik to record the wall time of every call."""

    def __init__(self):
        self.times: list[float] = []
        self.solved: list[bool] = []   # appended to, not counted up: the assignment calls IK from threads
        self._original = robot_module.RobotKinematics.ik

    def __enter__(self):
        original, times = self._original, self.times

        def timed(kin, *args, **kwargs):
            start = time.perf_counter()
            result = original(kin, *args, **kwargs)
            times.append(time.perf_counter() - start)
            self.solved.append(bool(result.ok))
            return result

        robot_module.RobotKinematics.ik = timed
        return self

    def __exit__(self, *exc):
        robot_module.RobotKinematics.ik = self._original

    @property
    def ok(self) -> int:
        return sum(self.solved)


def bench_stage(repeat: int) -> None:
    print("assign stage (best of %d), IK calls inside it" % repeat)
    print(f"{'plybook':24s} {'cell':18s} {'plies':>5s} {'infeas':>6s} {'options':>7s} {'single':>6s} {'far':>4s} "
          f"{'dropped':>7s} {'stage s':>8s} "
          f"{'IK calls':>8s} {'IK ok':>6s} {'IK med ms':>9s} {'IK p95 ms':>9s} {'IK share':>8s}")
    with tempfile.TemporaryDirectory() as tmp:
        parsed = {}
        for plybook, cell in SAMPLES:
            run_dir = Path(tmp) / f"{Path(plybook).stem}-{Path(cell).stem}"
            if plybook not in parsed:
                parse.run(ROOT / "data" / plybook, run_dir)
                parsed[plybook] = run_dir
            else:
                run_dir.mkdir()
                for name in ("plies.json", "dependencies.json"):
                    (run_dir / name).write_bytes((parsed[plybook] / name).read_bytes())
            best, best_ik = np.inf, None
            for _ in range(repeat):
                clear_remesh_cache()   # each repeat meshes its cloths anew, as `layup assign` does
                with TimedIk() as ik:
                    start = time.perf_counter()
                    artifact = assign.run(run_dir, cell=ROOT / "cells" / cell)
                    elapsed = time.perf_counter() - start
                if elapsed < best:
                    best, best_ik = elapsed, ik
            times = np.asarray(best_ik.times) * 1000
            options = sum(len(p.options) for p in artifact.plies)
            dropped = sum(len(p.dropped) for p in artifact.plies)
            infeasible = sum(p.infeasible_reason is not None for p in artifact.plies)
            single = sum(len(o.robots) == 1 for p in artifact.plies for o in p.options)
            far = sum(": not offered alone" in d for p in artifact.plies for d in p.dropped)
            print(f"{plybook:24s} {cell:18s} {len(artifact.plies):5d} {infeasible:6d} {options:7d} {single:6d} {far:4d} "
                  f"{dropped:7d} {best:8.2f} "
                  f"{len(times):8d} {best_ik.ok:6d} {np.median(times):9.3f} {np.percentile(times, 95):9.3f} "
                  f"{times.sum() / 1000 / best:8.0%}")


def random_poses(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """TCP poses pointing down (±20° tilt), over the table (x 0.3–3 m) and the mold (x 3.8–6.5 m), y within ±0.75 m."""
    poses = []
    for _ in range(n):
        x = rng.choice([rng.uniform(0.3, 3.0), rng.uniform(3.8, 6.5)])
        p = [x, rng.uniform(-0.75, 0.75), rng.uniform(0.86, 1.1)]
        yaw, tilt = rng.uniform(-np.pi, np.pi), rng.uniform(-0.35, 0.35)
        c, s = np.cos(yaw), np.sin(yaw)
        Rz = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        a = np.pi + tilt
        Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
        poses.append(pose(p, Rz @ Rx))
    return poses


def bench_ik(n: int) -> None:
    kin = RobotKinematics(load_cell(), "rob1")
    rng = np.random.default_rng(0)
    poses = random_poses(rng, n)
    rows = []
    cold, errors, ok = [], [], 0
    for X in poses:
        start = time.perf_counter()
        q, success, err = kin.ik(X)
        cold.append(time.perf_counter() - start)
        ok += success
        if success:
            X_back = kin.fk(q)
            errors.append(np.linalg.norm(X_back[:3, 3] - X[:3, 3]) * 1000)
    rows.append(("cold (home seed, carriage beside target)", np.asarray(cold), ok))
    warm, ok_warm = [], 0
    for X in poses:
        q, success, _ = kin.ik(X)
        if not success:
            continue
        X_near = X.copy()
        X_near[:3, 3] += rng.normal(size=3) * 0.02 / np.sqrt(3)
        start = time.perf_counter()
        _, success, _ = kin.ik(X_near, q)
        warm.append(time.perf_counter() - start)
        ok_warm += success
    rows.append(("warm (from a pose ~20 mm away)", np.asarray(warm), ok_warm))
    print()
    print(f"IK alone, rob1 of the default cell, {n} random poses (down ±20°, any yaw) over table and mold")
    print(f"{'start':42s} {'solves':>6s} {'ok':>5s} {'median ms':>9s} {'p95 ms':>7s} {'max ms':>7s}")
    for label, t, k in rows:
        t = t * 1000
        print(f"{label:42s} {len(t):6d} {k:5d} {np.median(t):9.3f} {np.percentile(t, 95):7.3f} {t.max():7.2f}")
    print(f"FK(IK(X)) position error over the solved poses: max {max(errors):.2e} mm")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--poses", type=int, default=300)
    args = parser.parse_args()
    bench_stage(args.repeat)
    bench_ik(args.poses)


if __name__ == "__main__":
    main()
