"""Contact kinematics and statics (Murray 1990, ch. 2) and constrained dynamics (ch. 3).

Public names are imported lazily (PEP 562) from the submodules:

>>> from grasp_control.mechanics import Contact, grasp_map, force_closure, prehensile
>>> from grasp_control.mechanics import manipulable, Plane, Sphere, rolling_rates
"""
from importlib import import_module

_PUBLIC = {
    # §2.2, §2.5
    "Contact": "contact", "grasp_map": "contact", "force_closure": "contact",
    "prehensile": "contact", "manipulable": "contact", "friction_cone_margin": "contact",
    # §2.3
    "Plane": "rolling", "Sphere": "rolling", "rolling_rates": "rolling",
    # §3.2
    "OpenChain": "dynamics",
}

__all__ = sorted(_PUBLIC)


def __getattr__(name):
    mod = _PUBLIC.get(name)
    if mod is None:
        raise AttributeError(f"module 'grasp_control.mechanics' has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{mod}"), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_PUBLIC))
