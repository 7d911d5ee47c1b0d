"""Exceptions of grasp_control. All are ValueError subclasses so callers can catch bad input
uniformly; each message names the function (or primitive) and the failed condition."""


class SingularityError(ValueError):
    """A matrix that the thesis assumes invertible or full rank is not (e.g. a singular J,
    a rank-deficient G, a singular relative curvature K_o + K̃_f)."""


class DimensionError(ValueError):
    """Array shapes that do not agree (e.g. attached robots whose dimensions do not match)."""
