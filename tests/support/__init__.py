"""Test scaffolding, not part of the product: toy A/W/V with the real port names (toys.py) and
their FMUs (toy_fmus.py), the Probe example component of the FMU adapter tests (probe.py and its
FMU script Probe.py). On the path as ``support`` (pyproject.toml, pytest ``pythonpath``)."""
