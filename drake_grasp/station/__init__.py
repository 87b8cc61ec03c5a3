"""The simulated station (plant, models, low-level control) and its scenario schema."""

from drake_grasp.station.models import FINGER_NAMES, TIP_FRAMES, TIP_RADIUS, require_drake_models
from drake_grasp.station.scenario import Gains, ObjectSettings, PlantSettings, Scenario, load_scenario
from drake_grasp.station.station import Station, make_station, object_pose_on_table

__all__ = [
    "FINGER_NAMES",
    "TIP_FRAMES",
    "TIP_RADIUS",
    "Gains",
    "ObjectSettings",
    "PlantSettings",
    "Scenario",
    "Station",
    "load_scenario",
    "make_station",
    "object_pose_on_table",
    "require_drake_models",
]
