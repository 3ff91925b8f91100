"""Write N generated plybooks (tests/factories/generator.py) into a folder, for benches and sweeps.

    .venv/bin/python bench/make_corpus.py N FOLDER [--seed0 0] [--plies 30] [--surface concave]
                                               [--dialect mixed] [--slivers] [--collada 0.2]

One ``<name>.xml`` per part (Collada-only plies' meshes in ``FOLDER/Collada/``), an
``index.json`` of every part's summary, and one table row per part on stdout.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "tests")]

from factories.generator import DIALECTS, SURFACES, corpus  # noqa: E402


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("n", type=int)
    parser.add_argument("folder", type=Path)
    parser.add_argument("--seed0", type=int, default=0)
    parser.add_argument("--plies", type=int, default=None, help="plies per part (default 5-60 at random)")
    parser.add_argument("--surface", choices=SURFACES, default=None, help="default: cycle through all")
    parser.add_argument("--dialect", choices=DIALECTS, default=None, help="default: cycle through all")
    parser.add_argument("--slivers", action="store_true", default=None, help="default: every other part")
    parser.add_argument("--decimals", type=int, default=None)
    parser.add_argument("--max-slope", type=float, default=40.0, help="degrees")
    parser.add_argument("--collada", type=float, default=0.0, help="share of Collada-only plies")
    args = parser.parse_args(argv)
    fixed = {k: v for k, v in (("n_plies", args.plies), ("surface", args.surface), ("dialect", args.dialect),
                               ("slivers", args.slivers), ("decimals", args.decimals)) if v is not None}
    summaries = []
    print(f"{'file':44} {'surface':>8} {'R mm':>6} {'plies':>5} {'nodes':>7} {'MB':>6}")
    for part in corpus(args.n, args.seed0, max_slope_deg=args.max_slope, collada=args.collada, **fixed):
        path = part.write(args.folder)
        summary = {**part.summary(), "file": path.name}
        summaries.append(summary)
        radius = f"{part.surface.radius:.0f}" if part.surface.radius else "-"
        print(f"{path.name:44} {summary['surface']:>8} {radius:>6} {summary['n_plies']:>5} "
              f"{summary['nodes']:>7} {summary['xml_bytes'] / 1e6:>6.2f}")
    (args.folder / "index.json").write_text(json.dumps(summaries, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
