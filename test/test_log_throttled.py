"""GraspNode.log_throttled: at most one message of a kind per period, the held-back count said
with the next one. (Why not rclpy's throttle_duration_sec: it inspects the caller's source on
every call, 1.8 ms each here — see the method's docstring.) The node part is a stub: only the
logger is used."""
from types import SimpleNamespace

from grasp_control.nodes import common
from grasp_control.nodes.common import GraspNode


class _Logger:
    def __init__(self):
        self.lines = []

    def error(self, text):
        self.lines.append(("error", text))

    def warning(self, text):
        self.lines.append(("warning", text))


def _stub():
    logger = _Logger()
    return SimpleNamespace(_log_last={}, _log_held={}, get_logger=lambda: logger), logger


def test_one_message_per_kind_and_period_then_the_count_of_those_held_back(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(common.time, "monotonic", lambda: clock[0])
    node, log = _stub()
    for i in range(5):                       # 5 failures within 0.4 s: the first goes out
        GraspNode.log_throttled(node, "error", "tick", f"tick {i} failed", 1.0)
        clock[0] += 0.1
    GraspNode.log_throttled(node, "warning", "reject:/a", "bad message", 1.0)   # another kind: out
    assert log.lines == [("error", "tick 0 failed"), ("warning", "bad message")]
    clock[0] = 101.2                         # the period is over: out, with the 4 held back
    GraspNode.log_throttled(node, "error", "tick", "tick 5 failed", 1.0)
    assert log.lines[-1] == ("error", "tick 5 failed (and 4 more like it in the last 1.2 s)")
    GraspNode.log_throttled(node, "error", "tick", "tick 6 failed", 1.0)
    assert len(log.lines) == 3
