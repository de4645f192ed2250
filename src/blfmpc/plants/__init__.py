"""The vehicles: the plant protocol, the unicycle and the integrators (`.base`) and the
Otter hull, 3-DOF, with its inner loop (`.marine`). `PLANTS` maps ``plant.name`` to a
plant class; both built-in plants are registered here."""

from blfmpc.plants.base import (INNER_LOOPS, INTEGRATORS, PLANTS, IdentityLoop, InnerLoop, Plant, Unicycle,
                                euler, register_plant, rk4, stepper, unicycle_rhs)
from blfmpc.plants.marine import MarineParams, MarinePlant, marine_params

register_plant("marine", params=MarineParams, section="marine", parse=marine_params,
               display_name="Otter USV (3-DOF)")(MarinePlant)

__all__ = ["INNER_LOOPS", "INTEGRATORS", "PLANTS", "IdentityLoop", "InnerLoop", "MarinePlant", "Plant", "Unicycle",
           "euler", "register_plant", "rk4", "stepper", "unicycle_rhs"]
