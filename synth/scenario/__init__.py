"""Scenario scripts: the model, the schema that reads and resolves a YAML file
into it, route geometry, the seeded random choices and file I/O.

A scenario is data, loaded with a safe YAML loader; a bad file raises
:class:`ScenarioError` naming the file, the field path, what was expected and
what was found.  See docs/scenarios.md and docs/architecture.md ("The scenario
package").

========================  ==========================================================
module                    holds
========================  ==========================================================
``model``                 the frozen dataclasses (Scenario, Road, Occluder, ...) and
                          their plain-data form (``Scenario.as_dict``)
``errors``                ScenarioError and how a wrong value is shown
``reader``                FieldReader: typed, range-checked reads; SCHEMA_LIMITS
``schema``                scenario_from_dict: top level, road, camera, lighting, occluders
``vehicles``              the vehicles: shape, colour, plate, trajectories
``routes``                route shorthands → waypoints (lanes, lane change, turns)
``draws``                 the seeded random choices, one stream each
``yaml_io``               reading files within the YAML limits, load/list/dump
========================  ==========================================================
"""
from .errors import ScenarioError
from .model import (COLOR_PALETTE, DIRECTIONS, OCCLUDER_KINDS, ROAD_KINDS, ROUTE_KINDS, CameraSpec, Lighting,
                    Occluder, Road, Scenario, Trajectory, VehicleSpec, Waypoint)
from .reader import SCHEMA_LIMITS
from .routes import lane_point
from .schema import scenario_from_dict
from .yaml_io import dump_scenario, list_scenarios, load_scenario

__all__ = [
    "ScenarioError", "Scenario", "Road", "Occluder", "Lighting", "VehicleSpec", "Trajectory",
    "Waypoint", "CameraSpec", "OCCLUDER_KINDS", "ROAD_KINDS", "DIRECTIONS", "ROUTE_KINDS", "COLOR_PALETTE",
    "load_scenario", "scenario_from_dict", "list_scenarios", "lane_point", "SCHEMA_LIMITS", "dump_scenario",
]
