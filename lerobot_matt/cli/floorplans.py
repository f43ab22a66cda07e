"""``lerobot-matt floorplans``: write generated (or loaded) floor plans as grey-level PNGs to inspect.

Example: ``lerobot-matt floorplans procedural-tight:{0..9} procedural-maze:3 --out plans/`` writes
``plans/procedural-tight_0.png`` ... (free 255, obstacle 0), which every ``--map`` reads back exactly.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from lerobot_matt.cli.map_arg import MAP_HELP, map_spec_arg


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "floorplans",
        help="write floor plans (generated or loaded) as grey-level PNGs",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("specs", nargs="+", type=map_spec_arg, help=f"{MAP_HELP} (FAMILY needs :SEED)")
    p.add_argument("--out", type=Path, required=True, help="output folder")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from lerobot_matt.envs.world.loaders import load_map, save_png

    for spec in args.specs:
        try:
            occ = load_map(spec)
        except ValueError as exc:
            print(f"lerobot-matt floorplans: error: {exc}", file=sys.stderr)
            return 2
        path = save_png(occ, args.out / f"{occ.name.replace(':', '_')}.png")
        print(f"{path}  {occ.width}x{occ.height} px, {occ.n_free} free px")
    return 0
