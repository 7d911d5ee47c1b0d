"""Compute the ``grasp`` keyframe of planar_hand.xml by 2-link inverse kinematics.

Reads the geometry (finger base positions, link lengths l1 = next body's pos, l2 = tip site
pos, tip radius, box position and half-width) from the MJCF itself, places each tip-sphere
centre at ``r - PENETRATION`` from its box face, at the box's mid-height, with the elbow
bent outward (away from the box), and prints the ``<key>`` element to paste into the XML.

    python sim_bridge/models/make_planar_hand_keyframe.py          # print the key
    python sim_bridge/models/make_planar_hand_keyframe.py --check  # compare with the XML

Planar 2R inverse kinematics (law of cosines): for a tip target p relative to the base,
cos q2 = (|p|^2 - l1^2 - l2^2) / (2 l1 l2), q1 = atan2(p_y, p_x) - atan2(l2 sin q2, l1 + l2 cos q2).
"""
from __future__ import annotations

import sys
from pathlib import Path

import mujoco
import numpy as np

XML = Path(__file__).resolve().parent / "planar_hand.xml"
PENETRATION = 1e-5  # m: small initial overlap so both contacts are active at t = 0


def ik_2r(p: np.ndarray, l1: float, l2: float, elbow_sign: float) -> tuple[float, float]:
    """Joint angles (q1, q2) of a planar 2R chain reaching p (base frame); elbow_sign = sign of q2."""
    c2 = (p @ p - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 < c2 < 1.0:
        raise ValueError(f"ik_2r: target {p} out of reach (cos q2 = {c2:.3f})")
    q2 = elbow_sign * np.arccos(c2)
    q1 = np.arctan2(p[1], p[0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return float(np.arctan2(np.sin(q1), np.cos(q1))), float(q2)


def compute(model: mujoco.MjModel) -> np.ndarray:
    """qpos of the grasp keyframe (box at its body pos, theta = 0)."""
    name = lambda t, n: mujoco.mj_name2id(model, t, n)  # noqa: E731
    box = name(mujoco.mjtObj.mjOBJ_BODY, "box")
    box_geom = name(mujoco.mjtObj.mjOBJ_GEOM, "box_geom")
    box_c = model.body_pos[box][:2]          # palm is at the world origin, unrotated
    half = model.geom_size[box_geom][0]
    qpos = np.zeros(model.nq)
    for side, sign, elbow in (("left", -1.0, -1.0), ("right", +1.0, +1.0)):
        b1 = name(mujoco.mjtObj.mjOBJ_BODY, f"{side}_finger_link1")
        b2 = name(mujoco.mjtObj.mjOBJ_BODY, f"{side}_finger_link2")
        tip = name(mujoco.mjtObj.mjOBJ_SITE, f"{side}_tip")
        r = model.geom_size[name(mujoco.mjtObj.mjOBJ_GEOM, f"{side}_tip_geom")][0]
        l1 = float(np.linalg.norm(model.body_pos[b2]))
        l2 = float(np.linalg.norm(model.site_pos[tip]))
        target = box_c + np.array([sign * (half + r - PENETRATION), 0.0])
        q1, q2 = ik_2r(target - model.body_pos[b1][:2], l1, l2, elbow)
        qpos[model.jnt_qposadr[name(mujoco.mjtObj.mjOBJ_JOINT, f"{side}_j1")]] = q1
        qpos[model.jnt_qposadr[name(mujoco.mjtObj.mjOBJ_JOINT, f"{side}_j2")]] = q2
    return qpos


def main(argv: list[str]) -> int:
    model = mujoco.MjModel.from_xml_path(str(XML))
    q = compute(model)
    print(f'<key name="grasp" qpos="{" ".join(f"{x:.9f}" for x in q)}"/>')
    if "--check" in argv:
        k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "grasp")
        err = float(np.max(np.abs(model.key_qpos[k] - q)))
        print(f"max |XML key - IK| = {err:.3e} rad")
        return 0 if err < 1e-8 else 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
