"""Conversions between the project's messages and numpy, with validation.

Every input message passes through here: a NaN/Inf, a wrong array length or an unknown
coordinate name raises :class:`BadMessage` naming the field, and the node counts and reports it
instead of acting on it (a node never dies of a malformed message)."""
from __future__ import annotations

from array import array
from typing import Sequence

import numpy as np
from grasp_control_msgs.msg import ExpectedState, RobotState

from grasp_control.checks import finite
from grasp_control.primitives.state import Expected, State

__all__ = ["BadMessage", "check_array", "check_names", "float_seq", "ReceivedState", "expected_from_msg", "expected_to_msg", "state_from_msg",
           "state_to_msg", "stamp_to_s", "s_to_stamp"]


class BadMessage(ValueError):
    """A message that fails validation; the text names the field."""


def stamp_to_s(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def ns_to_s(ns: int) -> float:
    """Sim time in s from integer nanoseconds, rounded exactly as :func:`stamp_to_s` rounds the
    same stamp (a leaf in the simulator's process must see the t a topic would carry)."""
    return ns // 1_000_000_000 + 1e-9 * (ns % 1_000_000_000)


def s_to_stamp(t: float, stamp) -> None:
    ns = int(round(t * 1e9))
    stamp.sec, stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000


def check_array(values, n: int | None, field: str, allow_empty: bool = True) -> np.ndarray | None:
    """A float64 sequence field (array.array('d') in a received message, or any sequence) as a
    numpy vector, checked: None if empty and ``allow_empty``; BadMessage naming the field for a
    wrong length or a NaN/Inf."""
    a = np.frombuffer(values, dtype=float) if isinstance(values, array) else np.asarray(values, dtype=float)
    if a.size == 0 and allow_empty:
        return None
    if n is not None and a.shape != (n,):
        raise BadMessage(f"field '{field}' has length {a.size}, expected {n}")
    if not finite(a):
        raise BadMessage(f"field '{field}' contains NaN or Inf")
    return a


def check_names(got: Sequence[str], expected: Sequence[str] | None, field: str) -> list[str]:
    got = list(got)
    if expected is not None and got != list(expected):
        unknown = [g for g in got if g not in expected]
        if unknown:
            raise BadMessage(f"field '{field}' has unknown coordinate names {unknown}; expected {list(expected)}")
        raise BadMessage(f"field '{field}' is {got}; expected {list(expected)} in this order")
    return got


def expected_from_msg(msg: ExpectedState, names: Sequence[str] | None, n_internal_force: int | None = None,
                      n_internal_velocity: int | None = None) -> Expected:
    n = len(names) if names is not None else len(msg.name)
    return Expected(
        t=stamp_to_s(msg.header.stamp),
        x=check_array(msg.position, n, "position"),
        xd=check_array(msg.velocity, n, "velocity"),
        xdd=check_array(msg.acceleration, n, "acceleration"),
        F=check_array(msg.force, n, "force"),
        Fi=check_array(msg.internal_force, n_internal_force, "internal_force"),
        xdi=check_array(msg.internal_velocity, n_internal_velocity, "internal_velocity"),
        names=check_names(msg.name, names, "name"),
    )


def float_seq(values) -> array:
    """A message's float64 sequence field from a numpy array (row-major) or None (empty): the
    generated setters take an array.array('d') as it is, a list element by element."""
    if values is None:
        return array("d")
    return array("d", np.ascontiguousarray(values, dtype=float).tobytes())


def expected_to_msg(e: Expected, frame_id: str = "") -> ExpectedState:
    m = ExpectedState()
    s_to_stamp(e.t, m.header.stamp)
    m.header.frame_id = frame_id
    m.name = list(e.names)
    m.position, m.velocity, m.acceleration, m.force = float_seq(e.x), float_seq(e.xd), float_seq(e.xdd), float_seq(e.F)
    m.internal_force, m.internal_velocity = float_seq(e.Fi), float_seq(e.xdi)
    return m


class ReceivedState(State):
    """A :class:`State` with the dynamic attributes that travelled with it (None = compensated)."""
    M: np.ndarray | None = None
    C: np.ndarray | None = None
    N: np.ndarray | None = None


def state_from_msg(msg: RobotState, names: Sequence[str] | None) -> ReceivedState:
    n = len(names) if names is not None else len(msg.name)
    x = check_array(msg.position, n, "position", allow_empty=False)
    xd = check_array(msg.velocity, n, "velocity", allow_empty=False)
    d = int(msg.dynamics_dim)
    s = ReceivedState(stamp_to_s(msg.header.stamp), x, xd, check_array(msg.acceleration, n, "acceleration"),
                      check_array(msg.force, n, "force"), check_array(msg.internal_force, None, "internal_force"),
                      check_array(msg.internal_velocity, None, "internal_velocity"), check_names(msg.name, names, "name"))
    if len(msg.mass_matrix):
        s.M = check_array(msg.mass_matrix, d * d, "mass_matrix").reshape(d, d)
        s.C = check_array(msg.coriolis_matrix, d * d, "coriolis_matrix").reshape(d, d)
        s.N = check_array(msg.gravity_force, d, "gravity_force")
    return s


def state_to_msg(s: State, M=None, C=None, N=None, frame_id: str = "", internal_force_names=(),
                 internal_velocity_names=()) -> RobotState:
    """RobotState from rd() and the uncompensated dynamics (None: compensated, sent empty)."""
    m = RobotState()
    s_to_stamp(s.t, m.header.stamp)
    m.header.frame_id = frame_id
    m.name = list(s.names)
    m.position, m.velocity = float_seq(s.x), float_seq(s.xd)
    m.acceleration, m.force = float_seq(s.xdd), float_seq(s.F)
    m.internal_force_name, m.internal_force = list(internal_force_names) if s.Fi is not None else [], float_seq(s.Fi)
    m.internal_velocity_name = list(internal_velocity_names) if s.xdi is not None else []
    m.internal_velocity = float_seq(s.xdi)
    if M is not None:
        m.dynamics_dim = int(M.shape[0])
        m.mass_matrix, m.coriolis_matrix, m.gravity_force = float_seq(M), float_seq(C), float_seq(N)
    return m
