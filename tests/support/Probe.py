"""FMU script of the Probe example component (tests/support/probe.py)."""

from fmus.adapter import ComponentSlave
from support.probe import ProbeComponent


class Probe(ComponentSlave):
    component_cls = ProbeComponent
