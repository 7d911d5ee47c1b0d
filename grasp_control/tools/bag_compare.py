"""bag_compare: compare two rosbag2 MCAP bags topic by topic, message by message.

    bag_compare BAG_A BAG_B [--topics T ...] [--ignore-header-stamp]

Messages of a topic are compared in log_time order. Equal CDR bytes are equal; otherwise
both are decoded with a rosbags typestore built from each bag's own schema records (so a bag
of custom types is compared without their Python packages) and compared field by field
(floats exactly, NaN equal to NaN); ``--ignore-header-stamp`` skips every ``header.stamp``.
Timing (log_time) is not compared. For each differing topic the first difference is printed
(topic, index, field path, both values). Exit 0 identical, 1 different, 2 bad input.
"""
from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import sys
from typing import Any

import numpy as np

from grasp_control.tools import bagfmt
from grasp_control.tools.bagfmt import BagError

PROG = "bag_compare"
_MISSING = object()


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0])
    ap.add_argument("bag_a", metavar="BAG_A")
    ap.add_argument("bag_b", metavar="BAG_B")
    ap.add_argument("--topics", nargs="+", metavar="T", help="compare only these topics")
    ap.add_argument("--ignore-header-stamp", action="store_true", help="do not compare header.stamp fields")
    return ap


def first_difference(a: Any, b: Any, path: str = "", ignore_stamp: bool = False) -> tuple[str, Any, Any] | None:
    """(field path, value in a, value in b) of the first difference between two decoded
    messages (rosbags dataclasses, numpy arrays, lists, scalars), or None if equal."""
    if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b):
        if type(a).__name__ != type(b).__name__:
            return path or "<type>", type(a).__name__, type(b).__name__
        for f in dataclasses.fields(a):
            if f.name == "__msgtype__":
                continue
            p = f"{path}.{f.name}" if path else f.name
            if ignore_stamp and f.name == "stamp" and path.split(".")[-1].split("[")[0] == "header":
                continue
            d = first_difference(getattr(a, f.name), getattr(b, f.name, _MISSING), p, ignore_stamp)
            if d:
                return d
        return None
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray) or isinstance(a, (list, tuple)):
        la, lb = list(a) if a is not _MISSING else [], list(b) if b is not _MISSING else []
        if len(la) != len(lb):
            return f"{path}.<len>", len(la), len(lb)
        for i, (x, y) in enumerate(zip(la, lb)):
            d = first_difference(x, y, f"{path}[{i}]", ignore_stamp)
            if d:
                return d
        return None
    if isinstance(a, float) or isinstance(b, float) or isinstance(a, np.floating):
        try:
            fa, fb = float(a), float(b)
        except (TypeError, ValueError):
            return path, a, b
        if fa == fb or (math.isnan(fa) and math.isnan(fb)):
            return None
        return path, fa, fb
    if a != b:
        return path, a, b
    return None


def compare(bag_a: str, bag_b: str, topics=None, ignore_stamp: bool = False) -> list[str]:
    """Human-readable differences between two bags (empty list: identical)."""
    ra, rb = bagfmt.BagReader(bag_a), bagfmt.BagReader(bag_b)
    names = list(topics) if topics else sorted(set(ra.topics) | set(rb.topics))
    diffs = []
    sa = sb = None
    for t in names:
        if t not in ra.topics or t not in rb.topics:
            where = "A" if t in ra.topics else "B" if t in rb.topics else "neither"
            diffs.append(f"{t}: topic only in {where} (A={bag_a}, B={bag_b})")
            continue
        ta, tb = ra.topics[t].type, rb.topics[t].type
        if ta != tb:
            diffs.append(f"{t}: type differs: A {ta}, B {tb}")
            continue
        ia, ib = ra.messages([t]), rb.messages([t])
        for i, (ma, mb) in enumerate(itertools.zip_longest(ia, ib)):
            if ma is None or mb is None:
                na, nb = ra.counts.get(t, 0), rb.counts.get(t, 0)
                diffs.append(f"{t}[{i}]: message count differs: A has {na}, B has {nb}")
                break
            if ma.data == mb.data:
                continue
            if sa is None:
                sa, sb = bagfmt.make_typestore(ra.schemas), bagfmt.make_typestore(rb.schemas)
            try:
                va, vb = sa.deserialize_cdr(ma.data, ta), sb.deserialize_cdr(mb.data, tb)
            except Exception as exc:
                diffs.append(f"{t}[{i}]: bytes differ and a message does not decode as {ta}: {exc}")
                break
            d = first_difference(va, vb, "", ignore_stamp)
            if d:
                diffs.append(f"{t}[{i}].{d[0]}: A={d[1]!r} B={d[2]!r}")
                break
    return diffs


def main(argv=None) -> int:
    argv = list(sys.argv if argv is None else argv)
    try:
        args = parser().parse_args(argv[1:])
    except SystemExit as e:
        return int(e.code or 0)
    try:
        diffs = compare(args.bag_a, args.bag_b, args.topics, args.ignore_header_stamp)
    except BagError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    if diffs:
        print(f"bags differ ({len(diffs)} topic(s)):")
        for d in diffs:
            print("  " + d)
        return 1
    print(f"bags identical: {args.bag_a} == {args.bag_b}")
    return 0


def entry():
    sys.exit(main())


if __name__ == "__main__":
    entry()
