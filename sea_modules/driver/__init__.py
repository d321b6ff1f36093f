"""The host driver: `ModuleGroup` and its errors (the parts are in this package)."""

from .readings import decode_feedback
from .errors import ConfigError, DiscoveryError, DriverError, StateError
from .group import ModuleGroup

__all__ = ["ConfigError", "DiscoveryError", "DriverError", "ModuleGroup", "StateError",
           "decode_feedback"]
