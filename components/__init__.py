"""Physics libraries of vortex-encounter: rotor (A), wake (W), interacting vortex (V).

Everything is non-dimensional as in Whitehouse & Brown: lengths by rotor radius R, velocities by
tip speed Omega R, time by 1/Omega, vorticity by Omega. Hub-fixed frame: x forward, y to port,
z up; free stream (-mu, 0, 0). See docs/architecture.md.
"""

from pathlib import Path as _Path

from components.numba_cache import configure as _configure_numba_cache

# before any kernel module is imported: see components/numba_cache.py
_configure_numba_cache(__name__, _Path(__file__).parent)
