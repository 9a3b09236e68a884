"""The FMI variables and the model description of an adapted component.

Everything here is a pure function of the component declaration (``Config`` fields made with
``param(...)``, ``ports(config)``) and the build configuration, so the builder (``fmus.build``)
and the FMU at run time (``fmus.adapter.ComponentSlave``) agree on it; the agreement is checked
through :func:`table_signature`.

Variables, in value-reference order (see :func:`variable_table`):

- every structural config field: causality ``local``, variability ``constant``, value from the
  build configuration (``resources/fmu_build_config.json``, written by ``fmus.build``);
- every other config field: causality ``parameter``, variability ``fixed``, FMI type from the
  field type (float Real, int Integer, bool Boolean, str String), start = the build
  configuration's value if given there, else the field default;
- every port of ``component_cls.ports(config)``: Real ``name[1]`` .. ``name[size]`` (or ``name``
  for a scalar port), causality input or output.

:func:`complete_xml` adds to pythonfmu's modelDescription what pythonfmu 0.7 leaves out (units,
``ModelStructure/InitialUnknowns``, the FMU-state capability flags).
"""

from __future__ import annotations

import dataclasses
import hashlib
import typing
from dataclasses import dataclass
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from components.common import Component
from fmus.bundle import IMPORTER_REQUIREMENTS, PREFIX

_TYPES = {bool: "Boolean", int: "Integer", float: "Real", str: "String"}
_DIMENSIONLESS = ("", "1", "-")



@dataclass(frozen=True)
class VarSpec:
    """One FMI scalar variable of an adapted component (value reference = position in table)."""

    name: str
    vtype: str          # "Real", "Integer", "Boolean", "String"
    causality: str      # "local" (structural constant), "parameter", "input", "output"
    start: Any
    description: str
    unit: str
    field: str | None = None   # config field this variable sets (parameters, aliased inputs)
    port: str | None = None    # port name (inputs and outputs)
    index: int = 0             # element of the port block (0-based)


def _field_type(config_cls, f: dataclasses.Field) -> type:
    try:
        hints = typing.get_type_hints(config_cls)
        t = hints.get(f.name, f.type)
    except Exception:  # unresolved forward references: fall back to the default's type
        t = f.type
    if t in _TYPES:
        return t
    for py in (bool, int, float, str):  # bool before int: bool is an int subclass
        if isinstance(f.default, py):
            return py
    raise ValueError(f"{config_cls.__name__}.{f.name}: type {t!r} has no FMI 2.0 scalar type")


def resolve_build(component_cls: type[Component], build_config: dict | None):
    """Split a (shared) build configuration for ``component_cls``.

    Returns (structural, parameter_starts): structural values for every structural field (the
    build configuration's value, else the field default) and the start values of every other
    field. Keys the component does not declare are ignored.
    """
    build_config = dict(build_config or {})
    structural, starts = {}, {}
    for f in dataclasses.fields(component_cls.Config):
        py = _field_type(component_cls.Config, f)
        value = build_config.get(f.name, f.default)
        if f.default is dataclasses.MISSING and f.name not in build_config:
            raise ValueError(f"{component_cls.kind}: config field {f.name} has no default and "
                             "is not in the build configuration")
        if py is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, py) or (py is int and isinstance(value, bool)):
            raise ValueError(f"{component_cls.kind}: build configuration {f.name}={value!r} is "
                             f"not of type {py.__name__}")
        (structural if f.metadata.get("structural") else starts)[f.name] = value
    return structural, starts


def variable_table(component_cls: type[Component], build_config: dict | None) -> list[VarSpec]:
    """Every FMI variable of the FMU of ``component_cls`` built with ``build_config``, in value
    reference order. Pure function of the component declaration and the build configuration,
    so the builder and the FMU at run time agree on it (checked through
    :func:`table_signature`)."""
    structural, starts = resolve_build(component_cls, build_config)
    config = component_cls.Config(**structural, **starts)
    ports = component_cls.ports(config)
    # a float field named like a scalar input is that input's initial value (the rotor's
    # theta0 and cyclic): FMI has one variable for both, the input, whose start value is the
    # field's value and whose value at construction time becomes the field's value
    scalar_inputs = {p.name for p in ports if p.causality == "input" and p.size == 1}
    aliased = {f.name for f in dataclasses.fields(component_cls.Config)
               if f.name in scalar_inputs and not f.metadata.get("structural")
               and _field_type(component_cls.Config, f) is float}
    specs: list[VarSpec] = []
    for f in dataclasses.fields(component_cls.Config):
        if f.name in aliased:
            continue
        py = _field_type(component_cls.Config, f)
        unit = f.metadata.get("unit", "1") or "1"
        desc = f.metadata.get("description", "") or f.name
        if unit not in _DIMENSIONLESS:
            desc = f"{desc} [{unit}]"
        choices = f.metadata.get("choices")
        if choices:
            desc += f"; one of {', '.join(map(str, choices))}"
        if f.metadata.get("structural"):
            specs.append(VarSpec(f.name, _TYPES[py], "local", structural[f.name],
                                 desc + " (structural: fixed when the FMU was built)", unit,
                                 field=f.name))
        else:
            specs.append(VarSpec(f.name, _TYPES[py], "parameter", starts[f.name], desc, unit,
                                 field=f.name))
    for causality in ("input", "output"):
        for port in ports:
            if port.causality != causality:
                continue
            base = port.description
            if port.unit not in _DIMENSIONLESS:
                base += f" [{port.unit}]"
            if port.layout:
                base += f", layout {port.layout} (C order)"
            for i, name in enumerate(port.fmi_names()):
                desc = base if port.scalar else f"{base}, element {i + 1} of {port.size}"
                field = port.name if port.name in aliased else None
                if field:
                    desc += (f"; its value at initialisation is also the configuration field "
                             f"{field}")
                specs.append(VarSpec(name, "Real", causality, float(port.start), desc,
                                     port.unit, field=field, port=port.name, index=i))
    names = [s.name for s in specs]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"{component_cls.kind}: FMI variable names clash: {dup}")
    return specs


def table_signature(specs: list[VarSpec]) -> str:
    """Hash of names, types and causalities, stored at build time and checked at run time."""
    h = hashlib.sha256()
    for s in specs:
        h.update(f"{s.name}|{s.vtype}|{s.causality}\n".encode())
    return h.hexdigest()[:16]


def requirements_note(module_name: str) -> str:
    """What the FMU needs from the importer, for the modelDescription ``description``.
    ``module_name`` is the component's module: inside an FMU, ``<bundle>.components...``."""
    top = module_name.split(".")[0]
    where = (f"its code is bundled in resources/{top} (package {top}: the project's components "
             "and fmus packages)" if top.startswith(PREFIX) else
             "its code is imported from the importer's path (not a bundled build)")
    return (f"Self-contained pythonfmu FMU: {where}; the importer's Python needs "
            f"{', '.join(IMPORTER_REQUIREMENTS)}.")


def model_description_text(component_cls: type[Component], build_config: dict | None,
                           specs: list[VarSpec]) -> str:
    """The modelDescription ``description``: component, structural configuration, timing (the
    component's ``timing_note`` for the build's start values) and what the importer must
    provide."""
    structural, starts = resolve_build(component_cls, build_config)
    timing = component_cls.timing_note(component_cls.Config(**structural, **starts))
    doc = (component_cls.__doc__ or component_cls.__name__).strip().splitlines()[0]
    struct = ", ".join(f"{s.name}={s.start}" for s in specs if s.causality == "local")
    return (f"{component_cls.kind} ({component_cls.__module__}.{component_cls.__name__}): {doc} "
            f"Structural configuration: {struct or 'none'}. {timing} "
            f"{requirements_note(component_cls.__module__)}")


def complete_xml(root: Element, specs: list[VarSpec], supports_state: bool) -> Element:
    """Add to pythonfmu's modelDescription ``root`` (in place) what pythonfmu 0.7 leaves out:
    units (with UnitDefinitions), ModelStructure/InitialUnknowns (every output: calculated in
    initialisation mode) and the FMU-state capability flags. Returns ``root``."""
    cosim = root.find("CoSimulation")
    state = "true" if supports_state else "false"
    cosim.set("canGetAndSetFMUstate", state)
    cosim.set("canSerializeFMUstate", state)

    units = sorted({s.unit for s in specs if s.vtype == "Real" and s.unit not in _DIMENSIONLESS})
    if units:
        unit_defs = Element("UnitDefinitions")
        for u in units:
            unit_el = SubElement(unit_defs, "Unit", {"name": u})
            if u == "rad":
                SubElement(unit_el, "BaseUnit", {"rad": "1"})
        root.insert(list(root).index(cosim) + 1, unit_defs)
    variables = root.find("ModelVariables")
    for s, sv in zip(specs, variables.findall("ScalarVariable")):
        if s.vtype == "Real" and s.unit not in _DIMENSIONLESS:
            sv.find("Real").set("unit", s.unit)

    structure = root.find("ModelStructure")
    outputs = [str(vr + 1) for vr, s in enumerate(specs) if s.causality == "output"]
    if outputs:
        initial = SubElement(structure, "InitialUnknowns")
        for index in outputs:
            SubElement(initial, "Unknown", {"index": index})
    return root
