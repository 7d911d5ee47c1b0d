"""sim_bridge: MuJoCo stands in for the hardware (the leaf DEFINE robots' rd/wr).

:mod:`sim_bridge.models` holds the MJCF files; the pure plant wrapper does not import rclpy,
the bridge node does.
"""
from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent / "models"


def model_path(name: str) -> Path:
    """Path of a bundled MJCF model, e.g. ``model_path("planar_hand.xml")``."""
    p = MODELS_DIR / name
    if not p.is_file():
        known = sorted(x.name for x in MODELS_DIR.glob("*.xml"))
        raise FileNotFoundError(f"sim_bridge model {name!r} not found in {MODELS_DIR}; known: {known}")
    return p
