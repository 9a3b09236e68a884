"""Shared fixtures: toy FMUs (built once per session) and a small toy run document."""

from __future__ import annotations

import copy

import pytest

TOY_RUN = {
    "components": "support.toys",
    "mode": "inprocess",
    "cases": {"levels": [0, 1, 2, 3], "mu": [0.1], "senses": ["positive"]},
    "time": {"steps_per_rev": 24, "spinup_revs": 2, "trim_revs": 2, "trim_max_iter": 5,
             "settle_revs": 2, "window_revs": 2},
    "output": {"plots": False, "progress": False, "history": True},
}


@pytest.fixture(scope="session")
def toy_fmu_dir(tmp_path_factory):
    from support.toy_fmus import build_toy_fmus

    d = tmp_path_factory.mktemp("fmus")
    build_toy_fmus(d / "toy")
    return d


@pytest.fixture
def toy_run(toy_fmu_dir):
    doc = copy.deepcopy(TOY_RUN)
    doc["fmu_dir"] = str(toy_fmu_dir)
    return doc
