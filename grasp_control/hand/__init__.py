"""The planar two-fingered hand of Murray (1990), §4.3, Fig. 4.5.

:mod:`grasp_control.hand.model` holds the kinematic/dynamic model read from the MJCF
(``sim_bridge/models/planar_hand.xml``): the functions f, J, g, G, M, C, N that the thesis'
§4.3 listing assumes.

>>> from grasp_control.hand import PlanarHand
"""
from grasp_control.hand.model import PlanarHand, contacts_in_box

__all__ = ["PlanarHand", "contacts_in_box"]
