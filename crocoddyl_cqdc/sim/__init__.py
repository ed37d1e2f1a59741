"""Plants: the CQDC model itself, and PyBullet (`crocoddyl_cqdc.sim.bullet`)."""

from .cqdc import PLANT_KAPPA, CQDCPlant
from .plant import BodyContacts, FingertipContacts, Observation, Plant, PlantInput, TorquePlant

__all__ = ["CQDCPlant", "Observation", "PLANT_KAPPA", "Plant", "PlantInput"]
