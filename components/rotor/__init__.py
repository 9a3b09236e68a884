"""Component A: the fully articulated rotor (flap-lag rigid blades, lifting line, Eq. 20 lift,
optional internal inflow models) and its trim. See docs/rotor.md."""

from components.rotor.component import RotorComponent
from components.rotor.config import (
    EQ20_LIFT_SLOPE,
    BladeProperties,
    RotorConfig,
    blade_properties,
    rigid_blade_points,
    station_nodes,
    validate_config,
)
from components.rotor.trim import PeriodicInflow, TrimResult, revolution_average, trim

__all__ = [
    "EQ20_LIFT_SLOPE",
    "BladeProperties",
    "PeriodicInflow",
    "RotorComponent",
    "RotorConfig",
    "TrimResult",
    "blade_properties",
    "revolution_average",
    "rigid_blade_points",
    "station_nodes",
    "trim",
    "validate_config",
]
