"""Driver for series-elastic actuator modules speaking protocol v1 over CAN (python-can)."""

from .bus import BusSpec, BusUnavailable, af_can_available, open_bus, parse_bus_spec
from .driver import ConfigError, DiscoveryError, DriverError, ModuleGroup, StateError
from .protocol import FaultCode, Nmt, State, Status
from .records import Counters, Discovery, FaultEvent, Feedback, Heartbeat

__all__ = [
    "BusSpec", "BusUnavailable", "ConfigError", "Counters", "Discovery", "DiscoveryError", "DriverError",
    "FaultCode", "FaultEvent", "Feedback", "Heartbeat", "ModuleGroup", "Nmt", "State",
    "StateError", "Status", "af_can_available", "open_bus", "parse_bus_spec",
]
