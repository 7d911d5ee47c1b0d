"""The values that travel through a control tree (Murray 1990 ch. 4).

:class:`State` is what ``rd()`` returns (eqs. 4.7, 4.14, 4.19–4.21) — sent up the tree;
:class:`Expected` is what ``wr()`` takes (eq. 4.10) — sent down. ``None`` means *nil*, as in the
thesis. Both carry the time ``t`` (s) they refer to. Pure dataclasses: the ROS adapters convert
them to grasp_control_msgs/RobotState and ExpectedState.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["State", "Expected"]


@dataclass
class State:
    """rd(): position x, velocity ẋ, acceleration ẍ (or nil), sensed force F (or nil), internal
    force F_i and internal velocity ẋ_i (or nil) at time t."""
    t: float
    x: np.ndarray
    xd: np.ndarray
    xdd: np.ndarray | None = None
    F: np.ndarray | None = None
    Fi: np.ndarray | None = None
    xdi: np.ndarray | None = None
    names: list[str] = field(default_factory=list)


@dataclass
class Expected:
    """wr(x_e, ẋ_e, ẍ_e, F_e, F_i) of eq. 4.10, plus the internal velocity ẋ_i,e (eq. 4.17),
    stamped with the time t it refers to. Any field may be nil (None)."""
    t: float
    x: np.ndarray | None = None
    xd: np.ndarray | None = None
    xdd: np.ndarray | None = None
    F: np.ndarray | None = None
    Fi: np.ndarray | None = None
    xdi: np.ndarray | None = None
    names: list[str] = field(default_factory=list)

    def at(self, t: float) -> "Expected":
        """The expected trajectory extrapolated to time t (between parent updates a child
        extrapolates): x(t) = x + ẋΔ + ½ẍΔ², ẋ(t) = ẋ + ẍΔ, Δ = t − self.t ≥ 0. Forces are held."""
        dt = t - self.t
        if dt <= 0.0:
            return self
        x, xd, xdd = self.x, self.xd, self.xdd
        if x is not None and xd is not None:
            x = x + xd * dt + (0.5 * dt * dt) * xdd if xdd is not None else x + xd * dt
        if xd is not None and xdd is not None:
            xd = xd + xdd * dt
        return Expected(t, x, xd, xdd, self.F, self.Fi, self.xdi, self.names)
