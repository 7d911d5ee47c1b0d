"""Conversions between the project's messages and numpy, with validation.

Every input message passes through here: a NaN/Inf, a wrong array length or an unknown
coordinate name raises :class:`BadMessage` naming the field, and the node counts and reports it
instead of acting on it (a node never dies of a malformed message)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from grasp_control_msgs.msg import ExpectedState, RobotState

__all__ = ["BadMessage", "Expected", "State", "expected_from_msg", "expected_to_msg",
           "state_from_msg", "state_to_msg", "stamp_to_s", "s_to_stamp"]


class BadMessage(ValueError):
    """A message that fails validation; the text names the field."""


def stamp_to_s(stamp) -> float:
    return stamp.sec + 1e-9 * stamp.nanosec


def s_to_stamp(t: float, stamp) -> None:
    ns = int(round(t * 1e9))
    stamp.sec, stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000


def _arr(values, n: int | None, field: str, allow_empty: bool = True) -> np.ndarray | None:
    a = np.asarray(values, dtype=float)
    if a.size == 0 and allow_empty:
        return None
    if n is not None and a.shape != (n,):
        raise BadMessage(f"field '{field}' has length {a.size}, expected {n}")
    if not np.all(np.isfinite(a)):
        raise BadMessage(f"field '{field}' contains NaN or Inf")
    return a


def _names(got: Sequence[str], expected: Sequence[str] | None, field: str) -> list[str]:
    got = list(got)
    if expected is not None and got != list(expected):
        unknown = [g for g in got if g not in expected]
        if unknown:
            raise BadMessage(f"field '{field}' has unknown coordinate names {unknown}; expected {list(expected)}")
        raise BadMessage(f"field '{field}' is {got}; expected {list(expected)} in this order")
    return got


@dataclass
class Expected:
    """wr(x_e, ẋ_e, ẍ_e, F_e, F_i) of eq. 4.10 with its stamp; None means nil."""
    t: float
    names: list[str]
    x: np.ndarray | None
    xd: np.ndarray | None
    xdd: np.ndarray | None
    F: np.ndarray | None
    Fi: np.ndarray | None = None
    xdi: np.ndarray | None = None

    def extrapolate(self, t: float):
        """x_e(t) = x_e + ẋ_e Δ + ½ ẍ_e Δ², ẋ_e(t) = ẋ_e + ẍ_e Δ, Δ = t − stamp (DESIGN: between
        parent updates a child extrapolates the expected trajectory)."""
        dt = max(0.0, t - self.t)
        xd = self.xd if self.xd is not None else None
        xdd = self.xdd
        x = self.x
        if x is not None and xd is not None:
            x = x + xd * dt + (0.5 * xdd * dt * dt if xdd is not None else 0.0)
        if xd is not None and xdd is not None:
            xd = xd + xdd * dt
        return x, xd, xdd


def expected_from_msg(msg: ExpectedState, names: Sequence[str] | None, n_internal_force: int | None = None,
                      n_internal_velocity: int | None = None) -> Expected:
    n = len(names) if names is not None else len(msg.name)
    return Expected(
        t=stamp_to_s(msg.header.stamp),
        names=_names(msg.name, names, "name"),
        x=_arr(msg.position, n, "position"),
        xd=_arr(msg.velocity, n, "velocity"),
        xdd=_arr(msg.acceleration, n, "acceleration"),
        F=_arr(msg.force, n, "force"),
        Fi=_arr(msg.internal_force, n_internal_force, "internal_force"),
        xdi=_arr(msg.internal_velocity, n_internal_velocity, "internal_velocity"),
    )


def _fill(values) -> list[float]:
    return [] if values is None else [float(v) for v in np.asarray(values, dtype=float).ravel()]


def expected_to_msg(e: Expected, frame_id: str = "") -> ExpectedState:
    m = ExpectedState()
    s_to_stamp(e.t, m.header.stamp)
    m.header.frame_id = frame_id
    m.name = list(e.names)
    m.position, m.velocity, m.acceleration, m.force = _fill(e.x), _fill(e.xd), _fill(e.xdd), _fill(e.F)
    m.internal_force, m.internal_velocity = _fill(e.Fi), _fill(e.xdi)
    return m


@dataclass
class State:
    """rd() of ch. 4 with the uncompensated dynamics (M, C, N) or None when compensated."""
    t: float
    names: list[str]
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray | None = None
    F: np.ndarray | None = None
    Fi: np.ndarray | None = None
    xdi: np.ndarray | None = None
    M: np.ndarray | None = None
    C: np.ndarray | None = None
    N: np.ndarray | None = None


def state_from_msg(msg: RobotState, names: Sequence[str] | None) -> State:
    n = len(names) if names is not None else len(msg.name)
    x = _arr(msg.position, n, "position", allow_empty=False)
    xd = _arr(msg.velocity, n, "velocity", allow_empty=False)
    d = int(msg.dynamics_dim)
    M = C = N = None
    if len(msg.mass_matrix):
        M = _arr(msg.mass_matrix, d * d, "mass_matrix").reshape(d, d)
        C = _arr(msg.coriolis_matrix, d * d, "coriolis_matrix").reshape(d, d)
        N = _arr(msg.gravity_force, d, "gravity_force")
    return State(stamp_to_s(msg.header.stamp), _names(msg.name, names, "name"), x, xd,
                 _arr(msg.acceleration, n, "acceleration"), _arr(msg.force, n, "force"),
                 _arr(msg.internal_force, None, "internal_force"),
                 _arr(msg.internal_velocity, None, "internal_velocity"), M, C, N)


def state_to_msg(s: State, frame_id: str = "") -> RobotState:
    m = RobotState()
    s_to_stamp(s.t, m.header.stamp)
    m.header.frame_id = frame_id
    m.name = list(s.names)
    m.position, m.velocity = _fill(s.x), _fill(s.xd)
    m.acceleration, m.force = _fill(s.xdd), _fill(s.F)
    m.internal_force, m.internal_velocity = _fill(s.Fi), _fill(s.xdi)
    if s.M is not None:
        m.dynamics_dim = int(s.M.shape[0])
        m.mass_matrix, m.coriolis_matrix, m.gravity_force = _fill(s.M), _fill(s.C), _fill(s.N)
    return m
