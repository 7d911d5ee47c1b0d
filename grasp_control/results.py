"""Writing the result of an in-process run: metrics as JSON, the raw trace as .npz."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np

__all__ = ["ResultFiles"]


class ResultFiles:
    """``write_json`` (the metrics) and ``write_trace`` (the raw arrays, .npz) of a run result
    with ``metrics`` and ``trace`` attributes; shared by the hand and the arm runners."""

    def write_json(self, path) -> None:
        Path(path).write_text(json.dumps(self.metrics, indent=2, sort_keys=True) + "\n")

    def write_trace(self, path) -> None:
        np.savez_compressed(path, **self.trace)
