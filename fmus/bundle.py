"""The code an FMU carries: whole packages copied into ``resources/`` under a unique name.

pythonfmu FMUs run in the importer's own Python process, and pythonfmu puts the FMU's
``resources/`` first on ``sys.path``. An FMU that imported ``components`` and ``fmus`` from the
importer's path would fail wherever the project is not installed, and would silently run
whatever version is installed. So each FMU carries the packages it runs (``components`` whole,
``fmus`` whole, and the package of its component class if that lies elsewhere) as
``resources/<bundle>/...``, where ``<bundle> = vortex_encounter_<12 hex digits of the hash of the
bundled files>``. Every absolute import of a bundled package in the bundled copy (and its
entry script) is rewritten at build time (``from components.rotor import X`` becomes
``from <bundle>.components.rotor import X``), as are string constants that name a bundled module
(``importlib.resources.files("components.analytic")``). Bundled modules share one
``sys.modules`` with everything else in the process (DESIGN.md §6): the unique name keeps two
FMUs built from different code apart, while FMUs built from the same code share one copy. The
entry script gets a unique module name too (``<Model>_<hash>``), because pythonfmu imports it
by that name.

What is left to the importer: a Python (>= 3.11) with numpy, scipy and numba
(:data:`IMPORTER_REQUIREMENTS`); pythonfmu's own Python files are bundled by pythonfmu.
"""

from __future__ import annotations

import ast
import hashlib
import re
import sys
from dataclasses import dataclass
from pathlib import Path

#: what the bundled code imports from the importer's Python (pyproject.toml's versions)
IMPORTER_REQUIREMENTS = ("python>=3.11", "numpy>=1.26", "scipy>=1.11", "numba>=0.59")
#: the packages every FMU carries (whole: their files are never listed here)
BUNDLED_PACKAGES = ("components", "fmus")
PREFIX = "vortex_encounter_"
_SKIP_DIRS = {"__pycache__"}
_SKIP_SUFFIXES = {".pyc", ".pyo", ".nbi", ".nbc"}


@dataclass(frozen=True)
class Bundle:
    """The files of one FMU's code: ``files`` maps a path inside the bundle (POSIX, e.g.
    ``components/rotor/kernels.py``) to the source file; ``packages`` are the dotted names
    whose imports are rewritten; ``name`` is the unique top-level package."""

    name: str
    files: dict[str, Path]
    packages: tuple[str, ...]
    digest: str
    #: modules of the bundled packages left out because they import a project package that is
    #: not bundled (the builder's command line imports the orchestrator's): they run on the
    #: host only, and no bundled module imports them
    left_out: tuple[str, ...] = ()

    def rewrite(self, relpath: str, data: bytes) -> bytes:
        if not relpath.endswith(".py"):
            return data
        return rewrite_imports(data.decode("utf-8"), self.name, self.packages).encode("utf-8")


def _package_files(root: Path, dotted: str, out: dict[str, Path]) -> None:
    top = root.joinpath(*dotted.split("."))
    for path in sorted(top.rglob("*")):
        rel = path.relative_to(root)
        if path.is_dir() or _SKIP_DIRS.intersection(rel.parts) or path.suffix in _SKIP_SUFFIXES:
            continue
        if any(part.startswith(".") for part in rel.parts):
            continue
        out[rel.as_posix()] = path


def collect(component_module: str, project_root: Path) -> Bundle:
    """The bundle of an FMU whose component class lives in ``component_module``: the name
    depends on the bundled files only, so FMUs built from the same code share it."""
    packages = list(BUNDLED_PACKAGES)
    top = component_module.split(".")[0]
    if top not in packages:  # e.g. a test component: bundle its own package
        module_file = Path(sys.modules[component_module].__file__).resolve()
        pkg = component_module.rsplit(".", 1)[0] if "." in component_module else None
        if pkg is None:
            raise ValueError(f"fmus.bundle: component module {component_module!r} is not in a "
                             "package; put it in one so that it can be bundled")
        root = module_file.parents[len(pkg.split("."))]
        packages.append(pkg)
    files: dict[str, Path] = {}
    for dotted in BUNDLED_PACKAGES:
        _package_files(project_root, dotted, files)
    if len(packages) > len(BUNDLED_PACKAGES):
        pkg = packages[-1]
        _package_files(root, pkg, files)
        parts = pkg.split(".")
        for i in range(1, len(parts)):  # parent folders of a nested package need __init__.py
            files.setdefault("/".join(parts[:i]) + "/__init__.py", None)
    host_only = sorted(d.name for d in project_root.iterdir()
                       if (d / "__init__.py").is_file() and d.name not in packages)
    left_out = []
    for rel, src in list(files.items()):
        if src is not None and rel.endswith(".py") and \
                unbundled_references(src.read_text(encoding="utf-8"), host_only):
            left_out.append(rel)
            del files[rel]
    gone = [r[:-3].replace("/", ".") for r in left_out]
    for rel, src in files.items():
        if src is not None and rel.endswith(".py"):
            bad = unbundled_references(src.read_text(encoding="utf-8"), gone)
            if bad:
                raise ValueError(f"fmus.bundle: {rel} imports {bad}, which is left out of "
                                 f"the FMU because it imports one of {host_only}")
    h = hashlib.sha256()
    for rel in sorted(files):
        h.update(rel.encode() + b"\0")
        h.update(files[rel].read_bytes() if files[rel] is not None else b"")
    digest = h.hexdigest()
    return Bundle(PREFIX + digest[:12], files, tuple(packages), digest, tuple(left_out))


def script_module_name(model: str, bundle: Bundle, script: Path) -> str:
    """The entry script's module name: pythonfmu imports it by name, so it is unique to the
    script and the bundle (``Rotor_<12 hex digits>``)."""
    h = hashlib.sha256(bundle.digest.encode() + b"\0" + script.read_bytes()).hexdigest()
    return f"{model}_{h[:12]}"


def _matches(module: str | None, packages) -> bool:
    return module is not None and any(module == p or module.startswith(p + ".")
                                      for p in packages)


_MODULE_PATH = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)+")


def rewrite_imports(source: str, bundle: str, packages) -> str:
    """``source`` with every absolute import of ``packages`` (and every string constant that is
    exactly a dotted module path in them) moved under the package ``bundle``.

    ``import a.b`` binds ``a``, so it becomes ``import bundle.a.b; from bundle import a``;
    ``import a.b as x`` becomes ``import bundle.a.b as x``; ``from a.b import x`` becomes
    ``from bundle.a.b import x``. Relative imports are left alone (they stay inside the bundle).
    """
    tree = ast.parse(source)
    lines = source.splitlines(keepends=True)
    offsets = [0]
    for line in lines:
        offsets.append(offsets[-1] + len(line))
    edits: list[tuple[int, int, str]] = []  # (start, end, replacement) in character offsets

    def span(node) -> tuple[int, int]:
        # ast offsets are in UTF-8 bytes within a line
        def pos(lineno, col):
            line = lines[lineno - 1]
            return offsets[lineno - 1] + len(line.encode()[:col].decode())
        return pos(node.lineno, node.col_offset), pos(node.end_lineno, node.end_col_offset)

    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and \
                _matches(node.module, packages):
            start, end = span(node)
            text = source[start:end]
            new = re.sub(r"^from\s+" + re.escape(node.module),
                         f"from {bundle}.{node.module}", text, count=1)
            edits.append((start, end, new))
        elif isinstance(node, ast.Import) and any(_matches(a.name, packages)
                                                  for a in node.names):
            start, end = span(node)
            parts, binds = [], []
            for a in node.names:
                if not _matches(a.name, packages):
                    parts.append(a.name + (f" as {a.asname}" if a.asname else ""))
                elif a.asname:
                    parts.append(f"{bundle}.{a.name} as {a.asname}")
                else:
                    parts.append(f"{bundle}.{a.name}")
                    binds.append(a.name.split(".")[0])
            new = "import " + ", ".join(parts)
            for b in dict.fromkeys(binds):
                new += f"; from {bundle} import {b}"
            edits.append((start, end, new))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                _MODULE_PATH.fullmatch(node.value) and _matches(node.value, packages):
            start, end = span(node)
            text = source[start:end]
            edits.append((start, end, text.replace(node.value, f"{bundle}.{node.value}", 1)))
    for start, end, new in sorted(edits, reverse=True):
        source = source[:start] + new + source[end:]
    return source


def unbundled_references(source: str, packages) -> list[str]:
    """What :func:`rewrite_imports` must have removed: absolute imports of ``packages`` and
    string constants naming one of their modules (``file:line: text`` each)."""
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and \
                _matches(node.module, packages):
            found.append(f"{node.lineno}: from {node.module} import ...")
        elif isinstance(node, ast.Import):
            found += [f"{node.lineno}: import {a.name}" for a in node.names
                      if _matches(a.name, packages)]
        elif isinstance(node, ast.Constant) and isinstance(node.value, str) and \
                _MODULE_PATH.fullmatch(node.value) and _matches(node.value, packages):
            found.append(f"{node.lineno}: {node.value!r}")
    return found


_PREAMBLE = """\
# Added by fmus.bundle. FMUs built from the same code share the package {name} in sys.modules,
# imported from the first one's resources folder, which its importer may delete when it frees
# that FMU: let the package's not yet imported modules be found in every copy on sys.path
# (pythonfmu puts this FMU's resources first on it). The copies are identical (same hash).
import sys as _sys  # noqa: E402
from pathlib import Path as _Path  # noqa: E402

for _name, _mod in list(_sys.modules.items()):
    if (_name == "{name}" or _name.startswith("{name}.")) and hasattr(_mod, "__path__"):
        for _entry in _sys.path:
            _copy = _Path(_entry or ".").joinpath(*_name.split("."))
            if _copy.is_dir() and str(_copy) not in _mod.__path__:
                _mod.__path__.insert(0, str(_copy))
"""


def entry_script(source: str, bundle: Bundle) -> str:
    """The FMU entry script: ``source`` (e.g. fmus/scripts/Rotor.py) with its imports
    rewritten and, after its docstring, the preamble that keeps the shared package importable
    (see _PREAMBLE)."""
    source = rewrite_imports(source, bundle.name, bundle.packages)
    body = ast.parse(source).body
    cut = 0
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
        cut = body[0].end_lineno
    lines = source.splitlines(keepends=True)
    return "".join(lines[:cut]) + "\n" + _PREAMBLE.format(name=bundle.name) + \
        "".join(lines[cut:])


def write(bundle: Bundle, dest: Path) -> Path:
    """Write the rewritten bundle to ``dest/<bundle.name>/``; return that folder."""
    top = dest / bundle.name
    top.mkdir(parents=True)
    (top / "__init__.py").write_text(
        f'"""Code bundled into an FMU by fmus.bundle (packages {", ".join(bundle.packages)}; '
        f'sha256 {bundle.digest}). Imports need: {", ".join(IMPORTER_REQUIREMENTS)}."""\n')
    for rel, src in bundle.files.items():
        target = top / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(bundle.rewrite(rel, src.read_bytes()) if src is not None else b"")
    return top
