"""Build the component FMUs (pythonfmu) for a structural configuration, with a build cache.

``build_fmu("Rotor", {"n_stations": 8}, "build/fmus")`` writes
``build/fmus/Rotor_N3_S8_<hash>.fmu`` plus a manifest ``Rotor_N3_S8_<hash>.json``. The file name
encodes the structural configuration (readable part for the common fields, then a hash of every
structural value and of every non-default parameter start value), so an orchestrator finds the
build that matches its configuration with :func:`fmu_path` / :func:`find_fmu`. A build is
skipped when an FMU of the same name exists and its manifest records the current source hash
(of the code the FMU carries, see ``fmus.bundle``, its entry script and the pythonfmu version).

Each FMU is self-contained: its ``resources/`` holds the packages ``components`` and ``fmus``
under a name unique to the code (``fmus.bundle``), so the importer needs only a Python with
numpy, scipy and numba.

The effective build configuration is ``fmus.config.DEFAULT_BUILD`` updated with the caller's
overrides; each component takes the fields its Config declares (see ``fmus.config``).

Command line: ``encounter build-fmus [--out DIR] [--config FILE] [--only NAME ...] [--force]``.
"""

from __future__ import annotations

import contextlib
import datetime
import hashlib
import importlib
import json
import os
import sys
import tempfile
from pathlib import Path

import fmus
from fmus import bundle
from fmus.adapter import BUILD_CONFIG_FILE
from fmus.config import merged_build
from fmus.model_description import resolve_build, table_signature, variable_table

#: FMU model name -> (module, class) of the component it adapts (the FMU script imports the same)
COMPONENTS: dict[str, tuple[str, str]] = {
    "Rotor": ("components.rotor", "RotorComponent"),
    "Wake": ("components.wake.component", "WakeComponent"),
    "Vortex": ("components.vortex.component", "VortexComponent"),
}
#: the FMUs ``encounter build-fmus`` builds by default
DEFAULT_FMUS = ("Rotor", "Wake", "Vortex")
DEFAULT_OUT = Path("build") / "fmus"
SCRIPTS = Path(__file__).parent / "scripts"
#: FMU scripts kept elsewhere than SCRIPTS/<name>.py (the tests register their Probe example:
#: tests/support/probe.py)
SCRIPT_FILES: dict[str, Path] = {}
PROJECT_ROOT = Path(fmus.__file__).resolve().parent.parent


class ComponentMissing(ImportError):
    """The component class an FMU adapts does not exist (yet)."""


def component_class(name: str):
    """The component class behind FMU ``name``; ComponentMissing if it is not available."""
    if name not in COMPONENTS:
        raise ValueError(f"fmus.build: unknown FMU {name!r}; known: {sorted(COMPONENTS)}")
    module_name, cls_name = COMPONENTS[name]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as exc:
        raise ComponentMissing(f"{module_name} cannot be imported ({exc})") from exc
    cls = getattr(module, cls_name, None)
    if cls is None:
        raise ComponentMissing(f"{module_name}.{cls_name} does not exist yet")
    return cls


def script_path(name: str) -> Path:
    return SCRIPT_FILES.get(name, SCRIPTS / f"{name}.py")


def _bundle(name: str):
    return bundle.collect(COMPONENTS[name][0], PROJECT_ROOT)


def source_hash(name: str, code=None) -> str:
    """Hash of what FMU ``name`` carries (its bundle ``code``, collected if not given, see
    fmus.bundle), its entry script and the pythonfmu version: the build cache key."""
    import pythonfmu

    code = _bundle(name) if code is None else code
    h = hashlib.sha256(f"pythonfmu {pythonfmu.__version__}\n".encode())
    h.update(code.digest.encode() + b"\0" + script_path(name).read_bytes())
    return h.hexdigest()[:16]


def _effective(name: str, build_config: dict | None):
    cls = component_class(name)
    structural, starts = resolve_build(cls, merged_build(build_config))
    defaults = resolve_build(cls, {})[1]
    overrides = {k: v for k, v in starts.items() if v != defaults[k]}
    return cls, structural, overrides


_ABBREV = (("n_blades", "N"), ("n_stations", "S"))


def fmu_stem(name: str, build_config: dict | None = None) -> str:
    """File stem of the FMU of ``name`` for ``build_config`` (see module docstring)."""
    _, structural, overrides = _effective(name, build_config)
    parts = [name]
    parts += [f"{a}{structural[k]}" for k, a in _ABBREV if k in structural]
    if all(f"lattice_n{c}" in structural for c in "xyz"):
        parts.append("L{}x{}x{}".format(*(structural[f"lattice_n{c}"] for c in "xyz")))
    blob = json.dumps({"structural": structural, "parameters": overrides}, sort_keys=True)
    parts.append("h" + hashlib.sha256(blob.encode()).hexdigest()[:8])
    return "_".join(parts)


def fmu_path(name: str, build_config: dict | None = None, out_dir=DEFAULT_OUT) -> Path:
    return Path(out_dir) / f"{fmu_stem(name, build_config)}.fmu"


def find_fmu(name: str, build_config: dict | None = None, out_dir=DEFAULT_OUT) -> Path | None:
    """The up-to-date FMU of ``name`` for ``build_config`` in ``out_dir``, or None."""
    path = fmu_path(name, build_config, out_dir)
    manifest = path.with_suffix(".json")
    if not (path.is_file() and manifest.is_file()):
        return None
    try:
        recorded = json.loads(manifest.read_text()).get("source_hash")
    except (OSError, ValueError):
        return None
    return path if recorded == source_hash(name) else None


def build_fmu(component_name: str, build_config: dict | None = None, out_dir=DEFAULT_OUT,
              *, force: bool = False) -> Path:
    """Build (or reuse) the FMU of ``component_name`` for ``build_config``; return its path.

    Raises ComponentMissing if the component class does not exist, ValueError for a bad build
    configuration (the component's own validation, run here so that no FMU with an invalid
    structure is ever written).
    """
    from pythonfmu import FmuBuilder

    cls, structural, overrides = _effective(component_name, build_config)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = fmu_path(component_name, build_config, out_dir)
    if not force and find_fmu(component_name, build_config, out_dir) is not None:
        return path

    stored_build = {**structural, **overrides}
    cls.validate_config(cls.Config(**structural, **resolve_build(cls, stored_build)[1]))
    specs = variable_table(cls, stored_build)
    signature = table_signature(specs)
    code = _bundle(component_name)
    script = script_path(component_name)
    script_module = bundle.script_module_name(component_name, code, script)
    with tempfile.TemporaryDirectory(prefix="fmubuild_") as tmp:
        stage = Path(tmp) / "stage"
        stage.mkdir()
        package = bundle.write(code, stage)
        staged_script = stage / f"{script_module}.py"
        staged_script.write_text(bundle.entry_script(script.read_text(), code))
        cfg_file = stage / BUILD_CONFIG_FILE
        cfg_file.write_text(json.dumps({"component": component_name,
                                        "class": f"{cls.__module__}.{cls.__name__}",
                                        "bundle": code.name,
                                        "build_config": stored_build,
                                        "signature": signature}, indent=1, sort_keys=True))
        partial = out_dir / f".{path.stem}.{os.getpid()}.partial.fmu"
        before = set(sys.modules)
        try:
            with _indented_by_elementtree():
                FmuBuilder.build_FMU(staged_script, dest=partial,
                                     project_files=[package, cfg_file])
        finally:
            # pythonfmu imported the staged copy to write the model description and left its
            # folder on sys.path: forget both, so that this process loads the FMU's own copy
            while str(stage) in sys.path:
                sys.path.remove(str(stage))
            for mod in set(sys.modules) - before:
                if mod == script_module or mod == code.name or mod.startswith(code.name + "."):
                    del sys.modules[mod]
        os.replace(partial, path)
    manifest = {
        "component": component_name,
        "class": f"{cls.__module__}.{cls.__name__}",
        "fmu": path.name,
        "structural": structural,
        "parameter_starts": overrides,
        "n_variables": len(specs),
        "signature": signature,
        "source_hash": source_hash(component_name, code),
        "bundle": code.name,
        "built": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }
    path.with_suffix(".json").write_text(json.dumps(manifest, indent=1, sort_keys=True))
    return path


class _IndentedXml:
    """What pythonfmu's builder gets from ``parseString(tostring(xml))``: the model description
    element itself, indented by ElementTree when printed. pythonfmu writes modelDescription.xml
    as ``parseString(tostring(xml)).toprettyxml()`` (serialise, parse into minidom, print),
    and for the 150 000 variables of W and V that was two thirds of ``encounter build-fmus``
    (cProfile: 91 of its 164 s). ``ET.indent`` and one serialisation give the same elements,
    attributes and indentation (compared once on W's: equal but for ElementTree's ``" />"``;
    tests/fmus/test_fmu_model_description.py reads them back and fmpy validates them)."""

    def __init__(self, element):
        self.element = element

    def toprettyxml(self, encoding: str = "UTF-8", indent: str = "\t") -> bytes:
        import xml.etree.ElementTree as ET

        root = self.element
        ET.indent(root, indent)
        # minidom's declaration, double-quoted (ElementTree's own is single-quoted)
        return (f'<?xml version="1.0" encoding="{encoding}"?>\n'
                + ET.tostring(root, encoding="unicode") + "\n").encode(encoding)


@contextlib.contextmanager
def _indented_by_elementtree():
    """pythonfmu's builder with ``tostring`` passing the element on and :class:`_IndentedXml`
    for ``parseString`` (both restored after; a pythonfmu without these names, used only to
    write modelDescription.xml in 0.7, is left as it is)."""
    from pythonfmu import builder

    names = {"tostring": lambda element, *args, **kwargs: element,
             "parseString": _IndentedXml}
    if not all(hasattr(builder, n) for n in names):
        yield
        return
    originals = {n: getattr(builder, n) for n in names}
    for n, f in names.items():
        setattr(builder, n, f)
    try:
        yield
    finally:
        for n, f in originals.items():
            setattr(builder, n, f)


# -- command line ------------------------------------------------------------------------------
def register(subparsers) -> None:
    p = subparsers.add_parser(
        "build-fmus", help="build the Rotor, Wake and Vortex FMUs (pythonfmu, FMI 2.0 CS)",
        description="Build the component FMUs for the default structural configuration "
                    "(fmus.config.DEFAULT_BUILD) updated with --config; up-to-date builds are "
                    "reused. Components that do not exist yet are reported and skipped.")
    p.add_argument("--out", default=str(DEFAULT_OUT), help="output folder (default build/fmus)")
    p.add_argument("--config", help="JSON file: a flat object of build-configuration overrides")
    p.add_argument("--only", nargs="+", choices=sorted(COMPONENTS), metavar="NAME",
                   help=f"build only these ({', '.join(sorted(COMPONENTS))})")
    p.add_argument("--force", action="store_true", help="rebuild even if up to date")
    p.set_defaults(func=_cmd_build)


def _cmd_build(args) -> int:
    from orchestrator.cli import UsageError

    overrides = {}
    if args.config:
        try:
            overrides = json.loads(Path(args.config).read_text())
        except (OSError, ValueError) as exc:
            raise UsageError(f"--config {args.config}: {exc}") from exc
        if not isinstance(overrides, dict):
            raise UsageError(f"--config {args.config}: expected a JSON object, got "
                             f"{type(overrides).__name__}")
    status = 0
    for name in args.only or DEFAULT_FMUS:
        try:
            cached = not args.force and find_fmu(name, overrides, args.out) is not None
            path = build_fmu(name, overrides, args.out, force=args.force)
        except ComponentMissing as exc:
            print(f"{name:7s} missing: {exc}; not built")
            continue
        except ValueError as exc:
            raise UsageError(f"{name}: {exc}") from exc
        except Exception as exc:  # a component that exists but does not build is a real error
            print(f"{name:7s} FAILED: {type(exc).__name__}: {exc}")
            status = 1
            continue
        manifest = json.loads(path.with_suffix(".json").read_text())
        word = "up to date" if cached else "built"
        print(f"{name:7s} {word}: {path} ({manifest['n_variables']} variables; structural "
              f"{manifest['structural']})")
    return status
