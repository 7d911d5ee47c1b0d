"""bag_record: record ROS 2 topics into a rosbag2 (Jazzy, v9) MCAP bag, without rosbag2.

    bag_record -o BAG_DIR [--all | TOPIC ...] [--max-bag-size BYTES] [--max-bag-duration S]
               [--overwrite] [--use-sim-time] [--ros-args ...]
    bag_record --repair BAG_DIR

Subscribes with ``raw=True`` (the exact CDR bytes on the wire, never re-serialised) to the
named topics or, with ``--all``, to every topic that has a publisher, and keeps discovering
topics (every 0.2 s) while it runs. The subscription QoS follows the publishers' offered QoS:
reliable only if every publisher is reliable, transient_local only if every publisher is;
history keep_last 1000 so that bursts are buffered, not dropped.

Times: ``log_time`` = the rmw's received timestamp (system clock, ns since epoch);
``publish_time`` = the source timestamp; with ``--use-sim-time`` log_time is the node clock
(``/clock``) at the callback instead, so a bag of a simulation is in simulation time (before
the first /clock message that clock reads 0). Each message's publisher sequence number goes
into the MCAP ``sequence`` field; the recorder counts gaps in it (messages the publisher sent
that never arrived) for topics with a single publisher.

Crash safety: chunks are closed at 768 KiB and at least every 0.5 s, with a 0.1 s reorder
window, so a SIGKILL loses at most ~0.7 s of data; ``--repair`` then makes the bag complete.
SIGINT / SIGTERM: the bag is completed (summary, metadata.yaml) and a per-topic summary is
printed; exit 0. Exit 2 on bad input (the message names it), 1 on an unexpected error.
"""
from __future__ import annotations

import argparse
import importlib
import sys
import time
import traceback

from grasp_control.tools import bagfmt
from grasp_control.tools.bagfmt import BagError, TopicInfo

PROG = "bag_record"
REORDER_WINDOW_NS = 100_000_000
FLUSH_INTERVAL_S = 0.5


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n\n")[0],
                                 epilog="SIGINT completes the bag; --repair fixes one cut off by SIGKILL.")
    ap.add_argument("topics", nargs="*", metavar="TOPIC", help="topics to record")
    ap.add_argument("-o", "--output", metavar="BAG_DIR", help="bag directory to create")
    ap.add_argument("-a", "--all", action="store_true", help="record every topic (also ones appearing later)")
    ap.add_argument("-b", "--max-bag-size", type=int, default=0, metavar="BYTES",
                    help="split into a new _N.mcap file beyond this size (0: no splitting)")
    ap.add_argument("-d", "--max-bag-duration", type=float, default=0.0, metavar="S",
                    help="split into a new _N.mcap file after this many seconds of log time (0: none)")
    ap.add_argument("--overwrite", action="store_true", help="replace an existing bag at BAG_DIR")
    ap.add_argument("--repair", metavar="BAG_DIR", help="rebuild metadata.yaml (and a complete .mcap) after a crash")
    ap.add_argument("--use-sim-time", action="store_true", help="log_time from /clock instead of the system clock")
    ap.add_argument("--chunk-size", type=int, default=768 * 1024, help=argparse.SUPPRESS)
    return ap


def qos_to_dict(q) -> dict:
    """rclpy QoSProfile -> metadata v9 profile dict."""
    def ns(d):
        n = getattr(d, "nanoseconds", 0)
        return None if not n or n >= 2**63 - 1 or n < 0 else n
    return bagfmt.qos_dict(q.history.name.lower(), max(int(q.depth), 0), q.reliability.name.lower(),
                           q.durability.name.lower(), ns(q.deadline), ns(q.lifespan), q.liveliness.name.lower(),
                           ns(q.liveliness_lease_duration), bool(q.avoid_ros_namespace_conventions))


def message_class(type_name: str):
    """The Python message class of 'pkg/msg/T' (rosidl_runtime_py if present, else importlib)."""
    try:
        from rosidl_runtime_py.utilities import get_message  # type: ignore
        return get_message(bagfmt.normalize_type(type_name))
    except ImportError:
        pass
    except (AttributeError, ModuleNotFoundError, ValueError) as exc:
        raise BagError(f"unknown message type {type_name!r}: {exc}") from None
    pkg, _, t = bagfmt.normalize_type(type_name).split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), t)
    except (ImportError, AttributeError) as exc:
        raise BagError(f"unknown message type {type_name!r}: {exc}") from None


def main(argv=None) -> int:
    argv = list(sys.argv if argv is None else argv)
    user = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
    try:
        args = parser().parse_args(user)
    except SystemExit as e:      # --help (0) or a usage error (2)
        return int(e.code or 0)
    if args.repair:
        try:
            rep = bagfmt.repair(args.repair)
        except BagError as exc:
            print(f"{PROG}: error: {exc}", file=sys.stderr)
            return 2
        for n in rep["notes"]:
            print(n)
        print(f"repaired {args.repair}: {rep['message_count']} messages in {', '.join(rep['files'])}")
        for t, n in sorted(rep["counts"].items()):
            print(f"  {t}: {n}")
        return 0
    if not args.output:
        print(f"{PROG}: error: -o BAG_DIR is required", file=sys.stderr)
        return 2
    if not args.all and not args.topics:
        print(f"{PROG}: error: name topics to record or use --all", file=sys.stderr)
        return 2
    if args.max_bag_size < 0 or args.max_bag_duration < 0:
        print(f"{PROG}: error: --max-bag-size and --max-bag-duration must be >= 0", file=sys.stderr)
        return 2
    try:
        writer = bagfmt.BagWriter(args.output, chunk_size=args.chunk_size, max_bytes=args.max_bag_size,
                                  max_duration_ns=int(args.max_bag_duration * 1e9), flush_interval=FLUSH_INTERVAL_S,
                                  overwrite=args.overwrite)
    except BagError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    try:
        return _record(args, argv, writer)
    except Exception:
        print(f"{PROG}: fatal error:\n{traceback.format_exc()}", file=sys.stderr)
        try:
            writer.close()
        except Exception:
            pass
        return 1


def _record(args, argv, writer: bagfmt.BagWriter) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.parameter import Parameter
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from grasp_control.nodes.executor import LeanExecutor

    rclpy.init(args=argv)
    overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if args.use_sim_time else []
    node = rclpy.create_node("bag_recorder", parameter_overrides=overrides)
    log = node.get_logger()
    wanted = [t if t.startswith("/") else "/" + t for t in args.topics]
    subs: dict = {}
    skipped: set = set()
    seq_state: dict = {}   # topic -> [first, last, gaps]
    npubs: dict = {}
    sim = args.use_sim_time
    clock = node.get_clock()

    def now_ns() -> int:
        return clock.now().nanoseconds if sim else time.time_ns()

    def make_cb(topic):
        def one(data, info):
            lt = clock.now().nanoseconds if sim else info["received_timestamp"]
            seq = info.get("publication_sequence_number") or 0
            writer.push(topic, data, lt, info["source_timestamp"], seq)
            if seq and npubs.get(topic) == 1:
                st = seq_state.get(topic)
                if st is None:
                    seq_state[topic] = [seq, seq, 0]
                else:
                    if seq > st[1] + 1:
                        st[2] += seq - st[1] - 1
                    st[1] = max(st[1], seq)
        return one

    def discover():
        names = dict(node.get_topic_names_and_types())
        cands = list(names) if args.all else wanted
        for topic in cands:
            infos = node.get_publishers_info_by_topic(topic)
            infos = [i for i in infos if not (i.node_name == node.get_name() and i.node_namespace == node.get_namespace())]
            if topic in subs:
                npubs[topic] = max(len(infos), npubs.get(topic, 0))
                continue
            if topic in skipped or not infos:
                continue
            ttype = infos[0].topic_type
            if any(i.topic_type != ttype for i in infos):
                log.warning(f"{topic}: publishers disagree on the type; recording {ttype}")
            try:
                cls = message_class(ttype)
                h = str(infos[0].topic_type_hash)
                ti = TopicInfo(topic, ttype, [qos_to_dict(i.qos_profile) for i in infos],
                               h if h.startswith("RIHS01_") else "")
                writer.add_topic(ti)
            except BagError as exc:
                log.error(f"not recording {topic}: {exc}")
                skipped.add(topic)
                continue
            rel = (ReliabilityPolicy.RELIABLE if all(i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                                                     for i in infos) else ReliabilityPolicy.BEST_EFFORT)
            dur = (DurabilityPolicy.TRANSIENT_LOCAL if all(i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                                           for i in infos) else DurabilityPolicy.VOLATILE)
            qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=rel, durability=dur)
            npubs[topic] = len(infos)
            subs[topic] = node.create_subscription(cls, topic, make_cb(topic), qos, raw=True)
            log.info(f"recording {topic} [{ttype}] ({rel.name.lower()}, {dur.name.lower()})")

    wall = rclpy.clock.Clock()   # timers on the steady/system clock even under sim time
    node.create_timer(0.2, discover, clock=wall)
    node.create_timer(0.05, lambda: writer.drain(now_ns() - REORDER_WINDOW_NS), clock=wall)
    discover()
    ex = LeanExecutor()      # takes every queued message of a ready subscription per wake-up
    ex.add_node(node)
    t0 = time.monotonic()
    try:
        ex.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        meta = writer.close()
        elapsed = time.monotonic() - t0
        try:
            node.destroy_node()
        except Exception:
            pass
        if rclpy.ok():
            rclpy.shutdown()
    info = meta["rosbag2_bagfile_information"]
    print(f"bag {writer.dir}: {info['message_count']} messages, {len(writer.topics)} topics, "
          f"{info['duration']['nanoseconds'] * 1e-9:.3f} s of log time in {elapsed:.1f} s, "
          f"files {info['relative_file_paths']}, clamped {writer.clamped}")
    print(f"{'topic':40s} {'type':40s} {'count':>8s} {'rate_hz':>9s} {'sent_by_seq':>11s} {'lost':>6s}")
    for name, ttype, n, rate in writer.summary_rows():
        st = seq_state.get(name)
        sent = f"{st[1] - st[0] + 1}" if st else "-"
        lost = f"{st[2]}" if st else "-"
        print(f"{name:40s} {ttype:40s} {n:8d} {rate:9.2f} {sent:>11s} {lost:>6s}")
    for t in sorted(set(wanted) - set(writer.topics)):
        print(f"{t:40s} {'(no publisher seen: not recorded)':40s} {0:8d}")
    sys.stdout.flush()
    return 0


def entry():
    sys.exit(main())


if __name__ == "__main__":
    entry()
