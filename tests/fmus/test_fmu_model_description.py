"""The timing and unit statements of the model descriptions agree with the configuration.

The timing sentence of each FMU comes from its component's ``timing_note`` for the build's start
values; what the rotor's code does with ``probe_timing`` (positions at t + 1.5 dt for 'midstep',
t + dt for 'end') is checked against the rotor's own geometry in
tests/rotor/test_rotor_trim.py. Here: the description says what the configuration selects, no
sentence anywhere in the XML says otherwise, and connected ports carry one unit spelling.
"""

from __future__ import annotations

import re

import pytest
from fmpy import read_model_description
from test_fmu_components import SMALL_BUILD, _component

from components.rotor import RotorConfig
from fmus.build import build_fmu


def _xml_text(md) -> str:
    return " ".join([md.description or ""] + [v.description or "" for v in md.modelVariables])


@pytest.mark.parametrize("timing", [None, "end", "midstep"])
def test_rotor_probe_timing_sentence_matches_configuration(timing, fmu_dir):
    _component("Rotor")
    build = dict(SMALL_BUILD) if timing is None else {**SMALL_BUILD, "probe_timing": timing}
    md = read_model_description(str(build_fmu("Rotor", build, fmu_dir)))
    selected = timing or RotorConfig.probe_timing  # the field default when the build is silent
    ahead = {"midstep": "t + 1.5 dt", "end": "t + dt"}[selected]
    assert f"probe_x the collocation points at {ahead} " in md.description, md.description
    assert f"probe_timing='{selected}'" in md.description
    assert f"start value {RotorConfig.initial_step!r}" in md.description
    start = {v.name: v.start for v in md.modelVariables}["probe_timing"]
    assert start == selected
    # no other sentence of the XML puts A's probes elsewhere
    text = _xml_text(md)
    for claim in re.findall(r"(?:probe[_ ]\w*|collocation points) (?:at|are) (t \+ [\d. ]*dt)",
                            text):
        assert claim.strip() in ("t + 1.5 dt", "t + dt"), claim
    assert "published as the positions at t + dt" not in text


@pytest.mark.parametrize("name", ["Wake", "Vortex"])
def test_provider_timing_sentence(name, fmu_dir):
    _component(name)
    md = read_model_description(str(build_fmu(name, SMALL_BUILD, fmu_dir)))
    assert "with this component's state at t + dt at the probe positions received at t" in \
        md.description
    probe = {v.name: v for v in md.modelVariables}["probe_x[1]"]
    assert "A's probe positions at t + dt" not in probe.description
    assert "t + 1.5 dt" in probe.description


def test_connected_ports_share_units(fmu_dir):
    units = {}
    for name in ("Rotor", "Wake", "Vortex"):
        _component(name)
        md = read_model_description(str(build_fmu(name, SMALL_BUILD, fmu_dir)))
        units[name] = {v.name.split("[")[0]: v.unit for v in md.modelVariables
                       if v.type == "Real"}
    # A -> W, W -> A, V -> A (orchestrator/graphs/level*.toml)
    assert units["Rotor"]["ll_gamma"] == units["Wake"]["ll_gamma"] == "OmegaR^2"
    assert units["Rotor"]["v_wake"] == units["Wake"]["v_probe"] == "OmegaR"
    assert units["Rotor"]["v_vortex"] == units["Vortex"]["v_probe"] == "OmegaR"
    assert units["Wake"]["v_ext"] == units["Vortex"]["v_lattice"]
    assert units["Rotor"]["probe_x"] == units["Wake"]["probe_x"] == "R"
    spellings = {u for table in units.values() for u in table.values() if u}
    assert len({u.replace(" ", "") for u in spellings}) == len(spellings), spellings


@pytest.mark.parametrize("name", ["Rotor", "Wake", "Vortex"])
def test_fmpy_validate_finds_no_problem(name, fmu_dir):
    # fmpy's schema, structure (InitialUnknowns, which pythonfmu leaves out) and unit checks
    from fmpy.validation import validate_fmu

    _component(name)
    assert validate_fmu(str(build_fmu(name, SMALL_BUILD, fmu_dir))) == []
