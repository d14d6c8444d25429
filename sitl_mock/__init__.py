"""sitl_mock: honest mock MAVLink 2 vehicles (ArduPlane-, ArduCopter- or PX4-like) for tests and demos.

The ArduPilot vehicles reproduce what real ArduPilot SITL was measured to do (parameters, stored
form of missions, boot window, telemetry, arming, flight limits); tests/sitl/test_contract_*.py
hold the mock and the real SITL to the same assertions.

Imports only pymavlink (and pymap3d/numpy for flight geodesy), never ``planner`` or ``gcs``.

    from sitl_mock import MockFleet
    with MockFleet(sysids=(1, 2, 3), personality="px4") as fleet:
        fleet.urls   # {sysid: "udpout:127.0.0.1:PORT"}; send something first (a HEARTBEAT)

    MockFleet(sysids=(1, 2), vehicle="plane", wind="7,250,1.5")   # wind, see docs/mock.md
    fleet.slow(2, 14.0, for_s=180.0); fleet.stall(1, 60.0)        # faults in flight
"""
from ._mav import MissionAckOpaque, MissionCountOpaque, opaque_id_of
from .faults import FaultSettings
from .fleet import MockFleet
from .fleet_config import DEFAULT_HOME, default_home
from .flight_params import FlightParams
from .items import FENCE, MISSION, RALLY, Item, mission_crc32
from .limits import ardupilot_flight, copter_top_speed_m_s
from .mission import MissionServer
from .params import ParamServer
from .personality import ARDUPILOT, PX4, Personality, get_personality, with_vehicle
from .track import TrackSample
from .vehicle import MockVehicle
from .flight_faults import FlightFault
from .wind import CALM, Wind

__all__ = [
    "MockFleet", "FaultSettings", "FlightParams", "Item", "MissionServer", "MockVehicle",
    "TrackSample", "Personality", "ARDUPILOT", "PX4", "get_personality", "MISSION", "FENCE",
    "RALLY", "mission_crc32", "opaque_id_of", "MissionAckOpaque", "MissionCountOpaque",
    "DEFAULT_HOME", "default_home", "ParamServer", "with_vehicle", "ardupilot_flight",
    "copter_top_speed_m_s", "Wind", "CALM", "FlightFault",
]
