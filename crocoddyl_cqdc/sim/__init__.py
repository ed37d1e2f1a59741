"""Plants: the CQDC model itself, PyBullet (`crocoddyl_cqdc.sim.bullet`) and Drake
(`crocoddyl_cqdc.sim.drake_env`, an optional extra)."""

from .cqdc import PLANT_KAPPA, CQDCPlant
from .plant import BodyContacts, FingertipContacts, Observation, Plant, PlantInput, TorquePlant

__all__ = ["CQDCPlant", "Observation", "PLANT_KAPPA", "Plant", "PlantInput"]
