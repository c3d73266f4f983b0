"""`rangeslam eval`: align a SLAM map to its ground truth and print the symmetric Chamfer distance."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

from ..errors import InputError
from ..evaluation import EvalOptions, PreprocessOptions, Transform2D, evaluate_maps
from ..evaluation.overlay import write_overlay

EPILOG = """examples:
  rangeslam eval --map out/house.yaml --gt ../shared/data/worlds/small_house.yaml
  rangeslam eval --map out/map.yaml --gt gt.yaml --overlay out/overlay.png --json out/eval.json
  rangeslam eval --map out/map.yaml --gt gt.yaml --no-furniture-filter --occupied-thresh 0.6

The transform printed maps SLAM-map coordinates onto ground-truth coordinates. Maps of different
resolutions are resampled to the ground truth's (refused beyond --max-resolution-ratio).
Method, rules and JSON fields: docs/evaluation.md.
"""


def _guess(text: str) -> Transform2D:
    try:
        x, y, th = (float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--initial-guess wants X_M,Y_M,THETA_DEG, got {text!r}") from None
    return Transform2D(x, y, math.radians(th))


def _scales(text: str) -> tuple[float, ...]:
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise InputError(f"--loss-scales wants comma-separated metres, got {text!r}") from None


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("eval", help="score a SLAM map against a ground-truth map (Chamfer distance)",
                       description=__doc__, epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--map", required=True, type=Path, help="SLAM map YAML (map_server format)")
    p.add_argument("--gt", required=True, type=Path, help="ground-truth map YAML")
    p.add_argument("--overlay", type=Path, help="write an overlay PNG (SLAM blue, ground truth red)")
    p.add_argument("--json", type=Path, help="write every figure as JSON")
    d = PreprocessOptions()
    g = p.add_argument_group("preprocessing (see docs/evaluation.md)")
    g.add_argument("--occupied-thresh", type=float, help="SLAM map occupancy threshold (default: its YAML's)")
    g.add_argument("--gt-occupied-thresh", type=float, help="ground-truth threshold (default: its YAML's)")
    g.add_argument("--min-component-area", type=float, default=d.min_component_area_m2, metavar="M2",
                   help="drop components smaller than this, both maps (default %(default)s)")
    g.add_argument("--no-furniture-filter", action="store_true", help="keep unsupported furniture-sized blobs")
    g.add_argument("--furniture-max-extent", type=float, default=d.furniture_max_extent_m, metavar="M",
                   help="largest bounding-box diagonal of a furniture blob (default %(default)s)")
    g.add_argument("--wall-support-gap", type=float, default=d.wall_support_gap_m, metavar="M",
                   help="blobs closer than this to a wall are kept (default %(default)s)")
    g.add_argument("--gt-keep-interior", action="store_true",
                   help="score thick ground-truth walls by all their cells, not only their surfaces")
    g.add_argument("--max-resolution-ratio", type=float, default=4.0,
                   help="refuse maps whose resolutions differ more (default %(default)s)")
    a = p.add_argument_group("alignment")
    a.add_argument("--rotation-step", type=float, default=3.0, metavar="DEG", help="coarse rotation step")
    a.add_argument("--hypotheses", type=int, default=8, help="coarse hypotheses refined (default %(default)s)")
    a.add_argument("--loss", choices=("cauchy", "huber"), default="cauchy", help="robust loss of the refinement")
    a.add_argument("--loss-scales", type=_scales, default=(0.5, 0.15), metavar="M,M",
                   help="annealed robust loss scales in metres (default 0.5,0.15)")
    a.add_argument("--initial-guess", type=_guess, metavar="X,Y,THETA_DEG",
                   help="an extra hypothesis (map -> ground truth)")
    a.add_argument("--no-global-search", action="store_true",
                   help="refine only --initial-guess (maps known to be roughly aligned)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.no_global_search and args.initial_guess is None:
        raise InputError("--no-global-search needs --initial-guess")
    opts = EvalOptions(max_resolution_ratio=args.max_resolution_ratio, initial_guess=args.initial_guess,
                       skip_coarse=args.no_global_search)
    for rules, thresh in ((opts.map_rules, args.occupied_thresh), (opts.gt_rules, args.gt_occupied_thresh)):
        rules.occupied_thresh = thresh
        rules.min_component_area_m2 = args.min_component_area
    opts.map_rules.furniture_filter = not args.no_furniture_filter
    opts.map_rules.furniture_max_extent_m = args.furniture_max_extent
    opts.map_rules.wall_support_gap_m = args.wall_support_gap
    opts.gt_rules.surface_only = not args.gt_keep_interior
    opts.coarse.rotation_step_deg = args.rotation_step
    opts.coarse.num_hypotheses = args.hypotheses
    opts.refine.loss = args.loss
    opts.refine.loss_scales_m = args.loss_scales

    result = evaluate_maps(args.map, args.gt, opts)
    t = result.transform
    pct = " ".join(f"{k} {v:.4f}" for k, v in result.percentiles.items())
    print(f"chamfer_mean_m: {result.chamfer_mean_m:.6f}")
    print(f"chamfer_median_m: {result.chamfer_median_m:.6f}")
    print(f"percentiles_m: {pct}")
    print(f"transform: x_m {t.x_m:.4f} y_m {t.y_m:.4f} theta_deg {t.theta_deg:.3f}")
    print(f"map_to_gt_mean_m: {result.map_to_gt.mean_m:.6f}  gt_to_map_mean_m: {result.gt_to_map.mean_m:.6f}")
    print(f"ambiguity: {result.ambiguity:.3f}  time_s: {result.timings['total_s']:.3f}")
    for note in result.notes:
        print(f"note: {note}")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        doc = {"map": str(args.map), "gt": str(args.gt), **result.to_dict()}
        args.json.write_text(json.dumps(doc, indent=2) + "\n")
    if args.overlay:
        title = (f"{args.map.name} vs {args.gt.name}: Chamfer mean {result.chamfer_mean_m * 100:.2f} cm, "
                 f"median {result.chamfer_median_m * 100:.2f} cm")
        write_overlay(args.overlay, result.gt_points, result.aligned_map_points, title)
    return 0
