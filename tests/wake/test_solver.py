"""The shared vorticity solver's one list of valid option combinations (components/vtm/solver.py)
and its configurations in W and V."""

from __future__ import annotations

import dataclasses

import pytest

from components.vortex import VortexComponent, VortexConfig
from components.vtm.solver import SolverOptions, validate_options
from components.wake import WakeComponent, WakeConfig


@pytest.mark.parametrize("changes,match", [
    ({"source": "deposit:cic", "stretching": "conservative"}, "deposit_kernel='cic' with "
     "stretching='conservative'"),
    ({"source": "perturbation", "project_interval": 3.0}, "project_interval=3.0 with the "
     "perturbation source"),
    ({"coupling": "lagged"}, "coupling='lagged'"),
    ({"stretching": "both"}, "stretching='both'"),
    ({"source": "deposit:ngp"}, "source='deposit:ngp'"),
    ({"project_interval": -1.0}, "project_interval=-1.0"),
    ({"max_substeps": 0}, "max_substeps=0"),
    ({"cfl": 0.0}, "cfl=0.0"),
    ({"curl_order": 3}, "curl_order=3"),
])
def test_refused_combinations_name_the_values(changes, match):
    with pytest.raises(ValueError, match=match):
        validate_options(dataclasses.replace(SolverOptions(), **changes), "test")


def test_accepted_combinations():
    for o in (SolverOptions(source="deposit:solenoidal", stretching="conservative"),
              SolverOptions(source="deposit:cic", stretching="gradient", project_interval=3.1),
              SolverOptions(source="perturbation", coupling="midpoint")):
        validate_options(o)


def test_components_are_configurations_of_the_one_solver():
    # docs/wake.md said CIC with conservative stretching "must not be used"; W now refuses it
    waf = dict(transport_scheme="waf", deposit_kernel="cic", project_interval=3.141592653589793)
    with pytest.raises(ValueError, match="deposit_kernel='cic'"):
        WakeComponent.validate_config(WakeConfig(stretching="conservative", **waf))
    WakeComponent.validate_config(WakeConfig(stretching="conservative",
                                             **{**waf, "deposit_kernel": "solenoidal"}))
    # the former defaults stay a valid configuration; the staggered scheme refuses the others'
    # deposit and the projection, naming what to give instead
    WakeComponent.validate_config(WakeConfig(**waf))
    with pytest.raises(ValueError, match="deposit_kernel='staggered' needs "
                       "transport_scheme='staggered'.*give it deposit_kernel='cic'"):
        WakeComponent.validate_config(WakeConfig(transport_scheme="waf"))
    with pytest.raises(ValueError, match="project_interval=3.14.*use project_interval=0"):
        WakeComponent.validate_config(WakeConfig(project_interval=3.14))
    w, v = WakeConfig(), VortexConfig()
    ow, ov = WakeComponent.solver_options(w), VortexComponent.solver_options(v)
    # one set of numerics: the same stretching form and coupling by default (the staggered
    # scheme has no separate stretching term: its curl form holds it); neither projects
    assert (ow.stretching, ow.coupling) == (ov.stretching, ov.coupling) == ("gradient",
                                                                            "extrapolated")
    # and one transport: the staggered constrained transport (V's default since session 20)
    assert ow.scheme == ov.scheme == "staggered"
    assert ow.source == "deposit:staggered" and ov.source == "perturbation"
    assert ov.project_interval == 0.0 and ow.project_interval == 0.0
    # W moves its wake with the second-order curl (face velocities of zero discrete
    # divergence), V keeps the fourth-order one (docs/wake.md "Velocity")
    assert (ow.curl_order, ov.curl_order) == (2, 4)
