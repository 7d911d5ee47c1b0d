"""The SCARA-wall experiment of Murray (1990) §3.6 (GE-A4 stand-in, Figs. 3.1-3.2).

:mod:`grasp_control.arm.tree` builds DEFINE(arm) -> ATTACH(J, I, h, nil, arm) -> CONTROL(hybrid
stiffness | Raibert-Craig); :mod:`grasp_control.arm.runner` runs it against the MuJoCo plant;
:mod:`grasp_control.arm.plot` draws Fig. 3.2.

>>> from grasp_control.arm import ScaraArm, build_tree, run_experiment   # doctest: +SKIP
"""
from grasp_control.arm.tree import ArmGains, ScaraArm, build_tree

__all__ = ["ArmGains", "ScaraArm", "build_tree", "run_experiment"]


def __getattr__(name):          # the runner imports the simulator; load it on demand (PEP 562)
    if name == "run_experiment":
        from grasp_control.arm.runner import run_experiment
        return run_experiment
    raise AttributeError(name)
