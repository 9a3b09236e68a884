"""Component W: the rotor wake, Eq. 13 of Whitehouse & Brown on a Cartesian grid (docs/wake.md);
the vorticity solver it configures lives in components/vtm."""

from components.wake.component import WakeComponent, WakeConfig

__all__ = ["WakeComponent", "WakeConfig"]
