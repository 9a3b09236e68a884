"""Where numba's on-disk cache of the ``@njit(cache=True)`` kernels goes.

``components/__init__.py`` calls :func:`configure` before any kernel module is imported, so the
choice is made before numba creates a cache for any kernel:

- **A checkout or an installed copy** (this package is ``components``): numba's default, the
  ``__pycache__`` folder beside the sources, when it is writable. When it is not (a checkout the
  user does not own), numba falls back to ``~/.cache/numba``, and when that is not writable
  either (a user without a home, e.g. ``nobody``), the import of every kernel module fails with
  "cannot cache function ...: no locator available". So for an unwritable source tree the
  cache goes to :func:`user_cache_dir` (``NUMBA_CACHE_DIR``, unless the user set it).
- **The copy bundled inside an FMU** (this package is ``<bundle>.components``, see
  ``fmus.bundle``): every importer extracts the FMU to a new temporary folder, and numba keys
  its cache by the source folder's absolute path, so the bundled kernels would be compiled
  again in every process (about 10 s for the rotor, a minute for the wake). A locator keyed by
  the bundle's name (which is derived from the hash of the bundled code) and the module's path
  inside the bundle puts the cache in ``<user cache>/<bundle>/...`` instead
  (``NUMBA_CACHE_DIR`` as the root if the user set it). numba still checks each cached kernel
  against the hash of its source file.
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

APP = "vortex-encounter"


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
        return True
    except OSError:
        return False


def user_cache_dir() -> Path:
    """The first writable of ``$XDG_CACHE_HOME/vortex-encounter/numba``,
    ``~/.cache/vortex-encounter/numba`` and ``<tmp>/vortex-encounter-<uid>/numba``."""
    candidates = []
    if os.environ.get("XDG_CACHE_HOME"):
        candidates.append(Path(os.environ["XDG_CACHE_HOME"]) / APP / "numba")
    home = Path(os.path.expanduser("~"))
    if str(home) != "~":
        candidates.append(home / ".cache" / APP / "numba")
    uid = os.getuid() if hasattr(os, "getuid") else os.getpid()
    candidates.append(Path(tempfile.gettempdir()) / f"{APP}-{uid}" / "numba")
    for c in candidates:
        if _writable(c):
            return c
    return candidates[-1]


def _set_cache_dir(path: Path) -> None:
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    if "numba" in sys.modules:  # numba read the environment already: tell its config too
        from numba.core import config

        config.CACHE_DIR = str(path)


def _inside_bundle(py_file, name: str) -> Path | None:
    """The folder of ``py_file`` relative to the nearest enclosing folder called ``name`` (the
    bundle), or None if no folder of its path has that name."""
    try:
        folder = Path(py_file).resolve().parent
    except OSError:
        return None
    for top in (folder, *folder.parents):
        if top.name == name:
            return folder.relative_to(top)
    return None


def _install_bundle_locator(bundle_dir: Path, root: Path) -> None:
    from numba.core import caching

    impl = getattr(caching, "CacheImpl", None) or caching._CacheImpl
    base = getattr(caching, "UserProvidedCacheLocator", None) or \
        caching._UserProvidedCacheLocator
    name = bundle_dir.name

    class BundleCacheLocator(base):
        """Cache of a kernel of the bundle ``name``: ``root/name/<folder inside the bundle>``.

        A kernel belongs to the bundle when a folder of its path is called ``name``, whichever
        extraction it is in: FMUs built from the same code share the bundle's package, imported
        from the first FMU's folder, but each later FMU's not yet imported modules come from its
        own folder (fmus.bundle's preamble). Matching only the first folder sent the Wake's and
        the Vortex's kernels (imported after the Rotor's) to numba's default cache beside their
        temporary sources, so they were compiled again in every process."""

        def __init__(self, py_func, py_file):
            super().__init__(py_func, py_file)
            self._cache_path = str(root / name / _inside_bundle(py_file, name))

        @classmethod
        def from_function(cls, py_func, py_file):
            if _inside_bundle(py_file, name) is None:
                return None
            # skip UserProvidedCacheLocator's test of config.CACHE_DIR: ours is self-contained
            return super(base, cls).from_function(py_func, py_file)

    if not any(getattr(c, "__name__", "") == "BundleCacheLocator" and
               getattr(c, "_bundle", None) == name for c in impl._locator_classes):
        BundleCacheLocator._bundle = name
        impl._locator_classes.insert(0, BundleCacheLocator)


def configure(package_name: str, package_dir: Path) -> None:
    """Choose numba's cache for the package ``package_name`` (``components`` or
    ``<bundle>.components``) in ``package_dir`` (see the module docstring)."""
    package_dir = Path(package_dir).resolve()
    if package_name != "components":  # the copy bundled inside an FMU
        user_root = os.environ.get("NUMBA_CACHE_DIR")
        root = Path(user_root) if user_root else user_cache_dir()
        _install_bundle_locator(package_dir.parent, root)
        return
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    if not _writable(package_dir / "__pycache__"):
        _set_cache_dir(user_cache_dir())
