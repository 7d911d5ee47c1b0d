"""grasp_control: hierarchical control of constrained robots after R. M. Murray (1990).

Layers, bottom up (each imports only those below it):

- :mod:`grasp_control.mechanics` — contact kinematics and statics (ch. 2), open-chain and
  constrained dynamics (ch. 3). Pure: numpy, scipy, Pinocchio.
- :mod:`grasp_control.control` — the control laws of §3.4–3.6 as pure functions.
- :mod:`grasp_control.primitives` — the robot object and DEFINE / ATTACH / CONTROL (ch. 4).
- :mod:`grasp_control.nodes` — thin rclpy adapters, one node per primitive level.

Nothing above ``nodes`` imports rclpy.
"""

__version__ = "0.1.0"
