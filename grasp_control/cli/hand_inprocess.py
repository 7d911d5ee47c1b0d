"""hand_inprocess: run one hand control tree of §4.3 in-process against MuJoCo and report.

    hand_inprocess --hierarchy fig4.6 --trajectory lift_rotate --duration 2.5 \\
                   --json metrics.json --trace trace.npz --print-tree

Prints the metrics (position/angle errors vs MuJoCo ground truth, friction-cone margins, slip,
grasp held) as JSON on stdout; a progress line goes to stderr. Exit status 0 on success, 2 on
bad arguments (argparse), 1 if the run itself fails (e.g. a singular configuration).
"""
from __future__ import annotations

import argparse
import json
import math
import sys

from grasp_control.hand.runner import TRAJECTORIES, run_inprocess
from grasp_control.hand.tree import HIERARCHIES

__all__ = ["main", "build_parser"]


def _duration(s: str) -> float:
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"duration must be a number of seconds, got {s!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"duration must be > 0 s, got {s}")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="hand_inprocess", description=__doc__.split("\n\n")[0])
    p.add_argument("--hierarchy", choices=HIERARCHIES, default="fig4.6",
                   help="control tree: fig4.6 (PD / feedforward / computed torque), ct_top "
                        "(centralized computed torque), pd_only (joint PD + gravity)")
    p.add_argument("--trajectory", choices=[t for t in TRAJECTORIES], default="lift_rotate",
                   help="desired box motion (default lift_rotate: 2 cm up, 10° in 1 s from t = 0.5 s)")
    p.add_argument("--duration", type=_duration, default=2.5, metavar="SECONDS", help="sim time (s), > 0")
    p.add_argument("--json", metavar="PATH", help="write the metrics as JSON to PATH")
    p.add_argument("--trace", metavar="PATH.npz", help="write the recorded trace (numpy .npz) to PATH")
    p.add_argument("--print-tree", action="store_true", help="print the control tree before the metrics")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        res = run_inprocess(args.hierarchy, args.trajectory, args.duration, progress=True)
    except ValueError as exc:        # SingularityError, DimensionError are ValueErrors
        print(f"hand_inprocess: {exc}", file=sys.stderr)
        return 1
    if args.print_tree:
        print(res.tree)
    if args.json:
        res.write_json(args.json)
    if args.trace:
        res.write_trace(args.trace)
    print(json.dumps(res.metrics, indent=2, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
