"""Plants: the CQDC model itself, and the torque plants of `crocoddyl_cqdc.sim.engines`
(PyBullet in `sim.bullet`, MuJoCo in `sim.mujoco_env`, Drake in `sim.drake_env`)."""

from .cqdc import PLANT_KAPPA, CQDCPlant
from .plant import BodyContacts, FingertipContacts, Observation, Plant, PlantInput, TorquePlant

__all__ = ["CQDCPlant", "Observation", "PLANT_KAPPA", "Plant", "PlantInput"]
