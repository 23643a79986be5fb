"""``moca-sim <verb>``: the command line. Run ``moca-sim <verb> --help`` for each verb."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from moca_sim.catalog.classes import ROOM_TYPES
from moca_sim.catalog.materials import STYLE_SPLITS
from moca_sim.errors import MocaSimError


def _scene_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--size", type=int, default=300, help="egocentric frame size in pixels (default 300)")
    p.add_argument("--views", type=int, default=3, help="number of egocentric views to render (default 3)")
    p.add_argument("--shadows", action="store_true", help="render shadows (about 10x slower without a GPU)")


def write_scene(room_type: str, seed: int, split: str, out: Path, size: int, views: int, shadows: bool) -> dict:
    """Generate, build and settle one scene; write its SceneSpec, pictures and a summary."""
    from moca_sim.scene import build_nav_grid, build_settled, generate_scene
    from moca_sim.viz.scene_pictures import write_scene_pictures

    t0 = time.perf_counter()
    spec = generate_scene(room_type, seed, split)
    t1 = time.perf_counter()
    built, data, report = build_settled(spec)
    t2 = time.perf_counter()
    grid = build_nav_grid(spec)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scene.json").write_text(spec.to_json())
    pictures = write_scene_pictures(built, data, grid, out, views=views, size=size, shadows=shadows, seed=seed)
    summary = {
        "scene_id": spec.scene_id,
        "hash": spec.hash(),
        "fixtures": len(spec.fixtures),
        "objects": len(spec.objects),
        "geoms": int(built.model.ngeom),
        "nav_cells": len(grid.cells),
        "generate_s": round(t1 - t0, 3),
        "build_settle_s": round(t2 - t1, 3),
        "settled": report.at_rest,
        "pictures": [p.name for p in pictures],
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    return summary


def cmd_scene(args: argparse.Namespace) -> int:
    summary = write_scene(args.room_type, args.seed, args.split, Path(args.out), args.size, args.views, args.shadows)
    print(json.dumps(summary, indent=1))
    print(f"wrote {args.out}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    out = Path(args.out)
    for room_type in ROOM_TYPES:
        s = write_scene(room_type, args.seed, args.split, out / room_type, args.size, args.views, args.shadows)
        print(f"{s['scene_id']:>22}: {s['fixtures']:3d} fixtures, {s['objects']:3d} objects, {s['geoms']:4d} geoms, "
              f"generate {s['generate_s']:.2f}s, build+settle {s['build_settle_s']:.2f}s -> {out / room_type}")
    print(f"demo written to {out.resolve()}")
    return 0


def cmd_catalog(args: argparse.Namespace) -> int:
    import cv2

    from moca_sim.viz.gallery import gallery

    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), cv2.cvtColor(gallery(args.tile, args.columns, args.seed, args.split), cv2.COLOR_RGB2BGR))
    print(f"wrote {out}")
    return 0


def parser() -> argparse.ArgumentParser:
    """The ``moca-sim`` argument parser."""
    top = argparse.ArgumentParser(prog="moca-sim", description="moca_sim: ALFRED-style household scenes on MuJoCo.")
    verbs = top.add_subparsers(dest="verb", required=True, metavar="VERB")

    p = verbs.add_parser("scene", help="generate one scene and write its SceneSpec and pictures",
                         description="Generate one procedural room, build and settle it in MuJoCo, and write "
                         "scene.json (the SceneSpec), topdown.png (with the navigation grid), ego_<k>.png "
                         "(egocentric views at 1.5 m) and summary.json into --out.")
    p.add_argument("--room-type", required=True, choices=ROOM_TYPES, help="ALFRED room type")
    p.add_argument("--seed", type=int, required=True, help="generation seed (non-negative integer)")
    p.add_argument("--split", default="seen", choices=STYLE_SPLITS,
                   help="style split: 'unseen' draws held-out textures and colours (default seen)")
    p.add_argument("--out", required=True, help="output folder")
    _scene_args(p)
    p.set_defaults(func=cmd_scene)

    p = verbs.add_parser("demo", help="the main job: one scene of each room type with pictures",
                         description="Generate one scene of each ALFRED room type and write each into --out/<RoomType>/.")
    p.add_argument("--out", default="out/demo", help="output folder (default out/demo)")
    p.add_argument("--seed", type=int, default=0, help="seed for every room (default 0)")
    p.add_argument("--split", default="seen", choices=STYLE_SPLITS, help="style split (default seen)")
    _scene_args(p)
    p.set_defaults(func=cmd_demo)

    p = verbs.add_parser("catalog", help="render every catalog class alone into one contact sheet",
                         description="Render each catalog class on its own and write a labelled contact sheet (PNG).")
    p.add_argument("--out", default="out/catalog.png", help="output PNG (default out/catalog.png)")
    p.add_argument("--tile", type=int, default=160, help="tile size in pixels (default 160)")
    p.add_argument("--columns", type=int, default=10, help="tiles per row (default 10)")
    p.add_argument("--seed", type=int, default=0, help="seed for sizes, shapes and colours (default 0)")
    p.add_argument("--split", default="seen", choices=STYLE_SPLITS, help="style split (default seen)")
    p.set_defaults(func=cmd_catalog)
    return top


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except MocaSimError as exc:
        print(f"moca-sim: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
