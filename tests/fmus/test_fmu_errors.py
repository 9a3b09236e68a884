"""Errors an importer sees (docs/fmus.md, Errors and logging).

pythonfmu 0.7 lets a Python slave return only fmi2OK, or fmi2Discard from fmi2DoStep (measured:
exit_initialization_mode returning False still gives fmi2OK, raising gives fmi2Fatal). So an
invalid parameter is logged as an error at fmi2EnterInitializationMode (the parameters as the
importer left them: not at each fmi2Set*, where a grid refined one field at a time passes through
states no one meant), again at fmi2ExitInitializationMode, and refused with fmi2Discard at the
first fmi2DoStep; every such message also goes to stderr as one line, for importers that
instantiated with logging off.
The orchestrator reports a missing, corrupted or foreign FMU in one line naming the file.
"""

from __future__ import annotations

import re
import zipfile

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Discard
from test_fmu_components import DT, SMALL_BUILD, _component

from fmus.build import build_fmu
from orchestrator.master import FmiLog, FmiNode, FmuLoadError


@pytest.mark.parametrize("logging_on", [True, False])
def test_invalid_parameter_reported_at_initialisation(logging_on, session_factory, fmu_dir,
                                                     capfd):
    _component("Rotor")
    sess = session_factory(build_fmu("Rotor", SMALL_BUILD, fmu_dir), logging_on=logging_on)
    capfd.readouterr()
    sess.fmu.setReal([sess.vr["solidity"]], [-0.05])
    assert capfd.readouterr().err == ""  # a later set may still cure it
    sess.fmu.setupExperiment(startTime=0.0)
    sess.fmu.enterInitializationMode()
    at_enter = capfd.readouterr().err
    assert "fmi2EnterInitializationMode" in at_enter and "solidity=-0.05" in at_enter, at_enter
    assert len(at_enter.strip().splitlines()) == 1
    if logging_on:
        assert any("fmi2EnterInitializationMode" in m and "solidity=-0.05" in m
                   for m in sess.errors())
    sess.fmu.exitInitializationMode()  # fmi2OK: pythonfmu cannot return fmi2Error here
    at_init = capfd.readouterr().err
    assert "fmi2ExitInitializationMode" in at_init and "solidity=-0.05" in at_init
    with pytest.raises(FMICallException) as exc:
        sess.fmu.doStep(0.0, DT)
    assert exc.value.status == fmi2Discard
    assert "solidity=-0.05" in capfd.readouterr().err
    if not logging_on:
        assert sess.messages == []  # the FMI log stayed silent, as the importer asked


def test_valid_again_before_initialisation(session_factory, fmu_dir, capfd):
    # an invalid value cured before fmi2EnterInitializationMode: the FMU runs, and says nothing
    _component("Rotor")
    sess = session_factory(build_fmu("Rotor", SMALL_BUILD, fmu_dir))
    capfd.readouterr()
    sess.fmu.setReal([sess.vr["solidity"]], [-0.05])
    sess.fmu.setReal([sess.vr["solidity"]], [0.05])
    sess.fmu.setupExperiment(startTime=0.0)
    sess.fmu.enterInitializationMode()
    sess.fmu.exitInitializationMode()
    sess.fmu.doStep(0.0, DT)
    assert sess.get([sess.vr["psi"]])[0] == pytest.approx(DT)
    assert capfd.readouterr().err == ""
    assert sess.errors() == []


def test_value_cured_in_initialisation_mode(session_factory, fmu_dir, capfd):
    # a set in initialisation mode may still cure what entering it reported
    _component("Rotor")
    sess = session_factory(build_fmu("Rotor", SMALL_BUILD, fmu_dir))
    sess.fmu.setReal([sess.vr["solidity"]], [-0.05])
    sess.fmu.setupExperiment(startTime=0.0)
    sess.fmu.enterInitializationMode()
    capfd.readouterr()
    sess.fmu.setReal([sess.vr["solidity"]], [0.05])
    sess.fmu.exitInitializationMode()
    sess.fmu.doStep(0.0, DT)
    assert sess.get([sess.vr["psi"]])[0] == pytest.approx(DT)
    assert capfd.readouterr().err == ""


def test_non_finite_input_is_one_line(session_factory, fmu_dir, capfd):
    _component("Rotor")
    sess = session_factory(build_fmu("Rotor", SMALL_BUILD, fmu_dir))
    sess.fmu.setupExperiment(startTime=0.0)
    sess.fmu.enterInitializationMode()
    sess.fmu.exitInitializationMode()
    capfd.readouterr()
    sess.fmu.setReal([sess.vr["v_wake[3]"]], [float("nan")])
    with pytest.raises(FMICallException) as exc:
        sess.fmu.doStep(0.0, DT)
    assert exc.value.status == fmi2Discard
    errors = sess.errors()
    assert len(errors) == 1 and "v_wake[3] = nan" in errors[0], errors
    assert "\n" not in errors[0] and "Traceback" not in errors[0]
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "v_wake[3] = nan" in err[0]


def _copy(src, dst, keep=lambda n: True, change=lambda n, d: d):
    with zipfile.ZipFile(src) as z, zipfile.ZipFile(dst, "w") as out:
        for n in z.namelist():
            if keep(n):
                out.writestr(n, change(n, z.read(n)))
    return dst


def test_orchestrator_reports_unusable_fmus_in_one_line(fmu_dir, tmp_path):
    _component("Rotor")
    good = build_fmu("Rotor", SMALL_BUILD, fmu_dir)
    truncated = tmp_path / "truncated.fmu"
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    flipped = bytearray(good.read_bytes())
    with zipfile.ZipFile(good) as z:  # a byte inside the compressed model description
        info = z.getinfo("modelDescription.xml")
    flipped[info.header_offset + 30 + len(info.filename) + info.compress_size // 2] ^= 0xFF
    corrupted = tmp_path / "corrupted.fmu"
    corrupted.write_bytes(bytes(flipped))
    text = tmp_path / "text.fmu"
    text.write_text("not an FMU\n")
    windows_only = _copy(good, tmp_path / "win.fmu", keep=lambda n: "linux64" not in n)
    me_only = _copy(good, tmp_path / "me.fmu", change=lambda n, d: re.sub(
        rb"<CoSimulation[^>]*/>", b'<ModelExchange modelIdentifier="Rotor"/>', d)
        if n == "modelDescription.xml" else d)
    no_md = _copy(good, tmp_path / "nomd.fmu", keep=lambda n: n != "modelDescription.xml")
    cases = {tmp_path / "missing.fmu": "no such file", truncated: "corrupted",
             corrupted: "corrupted", text: "not an FMU", windows_only: "no binary",
             me_only: "co-simulation", no_md: "no modelDescription.xml"}
    for path, needle in cases.items():
        with pytest.raises(FmuLoadError) as exc:
            FmiNode("rotor", path, {}, FmiLog(echo=False))
        message = str(exc.value)
        assert needle in message and str(path) in message, message
        assert "\n" not in message
    node = FmiNode("rotor", good, {}, FmiLog(echo=False))  # the good one still loads
    node.terminate()
    assert np.isfinite(DT)


def test_a_failing_fmu_quotes_only_its_own_log(fmu_dir):
    # the cases of a sweep's trim group share one FmiLog, and their FMUs have the same instance
    # names: a node quotes the messages logged since it was created, never an earlier case's
    # (measured before 2026-12-24: the second of two failing V cases quoted the first's error)
    from components.common import ComponentError

    _component("Rotor")
    path = build_fmu("Rotor", SMALL_BUILD, fmu_dir)
    log = FmiLog(echo=False)
    messages = []
    for solidity in (-0.05, -0.07):
        node = FmiNode("rotor", path, {"solidity": solidity}, log)
        node.bind([], [])
        node.init_begin(0.0)
        node.init_end()
        with pytest.raises(ComponentError) as exc:
            node.step(0.0, DT)
        node.terminate()
        messages.append(str(exc.value).split("; log: ", 1)[1])
    assert "solidity=-0.05" in messages[0]
    assert "solidity=-0.07" in messages[1] and "solidity=-0.05" not in messages[1]
    assert any("solidity=-0.05" in m[3] for m in log.messages)   # the log keeps everything
