"""What every component shares: the lifecycle and port declarations (component.py) and the trim
result (trim.py)."""

from components.common.component import Component, ComponentError, Port, param

__all__ = ["Component", "ComponentError", "Port", "param"]
