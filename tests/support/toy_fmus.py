"""Build FMUs of the toy components (tests/support/toys.py) with the project's generic adapter
(fmus/adapter.py), for tests of the FMI master and the SSP export that must not depend on the
physics libraries. The toys are built with their default (structural) configuration."""

from __future__ import annotations

import tempfile
from pathlib import Path

TOY_CLASSES = {"Rotor": "ToyRotor", "Wake": "ToyWake", "Vortex": "ToyVortex"}

_SCRIPT = '''"""FMU script of the toy {kind} (support.toys.{cls}), built by toy_fmus."""
from fmus.adapter import ComponentSlave
from support.toys import {cls}


class Toy{kind}(ComponentSlave):
    component_cls = {cls}
'''


def build_toy_fmus(out_dir: str | Path, kinds=("Rotor", "Wake", "Vortex")) -> dict[str, Path]:
    """Build (or reuse) Toy<Kind>.fmu in out_dir; returns {kind: path}."""
    from pythonfmu.builder import FmuBuilder

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for kind in kinds:
        target = out / f"Toy{kind}.fmu"
        if not target.is_file():
            with tempfile.TemporaryDirectory(prefix="toyfmu_") as tmp:
                # a module name of its own per FMU: bundled modules collide by name (DESIGN 6)
                script = Path(tmp) / f"encounter_toy_{kind.lower()}.py"
                script.write_text(_SCRIPT.format(kind=kind, cls=TOY_CLASSES[kind]))
                FmuBuilder.build_FMU(script, dest=target)
        paths[kind] = target
    return paths
