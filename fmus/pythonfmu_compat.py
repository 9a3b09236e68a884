"""Every workaround for pythonfmu 0.7 that the adapter needs, each with the reason (measured).

pythonfmu runs the FMU's Python inside the importer's own process; its C wrapper, not the Python
code, decides the FMI status of each call. What it gets wrong or leaves out, and where this
project compensates:

1. **Exceptions are fatal and leave a dangling slave.** Any Python exception in a callback gives
   fmi2Fatal *and* the wrapper drops its reference to the Python slave object, so the next FMI
   call on the instance (even fmi2Terminate) can crash the importer (measured: a segfault in
   fmi2Terminate after a garbage collection). The adapter therefore catches every exception in
   every callback and logs it (``ComponentSlave`` in ``fmus.adapter``); a Python callback can
   only make the wrapper return fmi2OK, or fmi2Discard from ``do_step`` returning False.
2. **Reference-count bug at instantiation** (:func:`keep_script_namespace_alive`).
3. **Abort at process exit** when scipy's BLAS/LAPACK are first loaded inside an FMI call
   (:func:`preload_blas`).
4. **One getter and setter per variable.** pythonfmu registers variables with a Python getter
   and setter each (0.2–0.5 µs a value); the adapter overrides the bulk ``get_real`` /
   ``set_real`` with numpy lookups and registers no-op accessors (:func:`noop_get`,
   :func:`noop_set`) only because ``register_variable`` wants them.
5. **FMU state covers only variables with setters.** pythonfmu's default ``_get_fmu_state``
   stores the values of settable variables, not the component's internal arrays; the adapter
   overrides ``_get_fmu_state`` / ``_set_fmu_state`` with the component's ``get_state``.
6. **The model description lacks units, InitialUnknowns and the state flags** (``fmpy validate``
   complains): ``fmus.model_description.complete_xml`` adds them.
7. **The resources location** reaches the slave as the importer passed it, a path or a
   ``file://`` URI (:func:`resources_path`).
"""

from __future__ import annotations

import sys
from pathlib import Path
from urllib.parse import unquote, urlparse

#: references to FMU script module namespaces, see keep_script_namespace_alive
_SCRIPT_GLOBALS_KEEPALIVE: list[dict] = []


def keep_script_namespace_alive(cls: type) -> None:
    """Compensate a reference-count bug of pythonfmu 0.7's C wrapper (call it from
    ``__init_subclass__`` of the slave base class).

    On every fmi2Instantiate the wrapper's findClass re-executes the FMU script in the
    namespace of the (cached) script module and then Py_DECREFs that namespace dict, which it
    only borrowed (PyModule_GetDict). Without compensation the script module's ``__dict__`` is
    freed at the first instantiation and the second instantiation of the same FMU in the process
    segfaults (measured). The class statement of the script runs once per import and once per
    findClass (with the module's ``__name__``, so ``cls.__module__`` names it), so holding one
    more reference to that namespace each time it runs keeps the count right (a pointer leaked
    per instance).
    """
    module = sys.modules.get(cls.__module__)  # the script module, also during findClass
    if module is not None:
        _SCRIPT_GLOBALS_KEEPALIVE.append(module.__dict__)


def preload_blas() -> None:
    """Load scipy's BLAS/LAPACK bindings now, when the FMU script is imported.

    Measured: when numba first loads scipy's BLAS/LAPACK bindings (scipy.libs' own libgfortran
    and OpenBLAS) inside a pythonfmu call (e.g. fmi2ExitInitializationMode of the rotor, whose
    kernels use them), the importer aborts at process exit with "corrupted double-linked list"
    in libgfortran's unit clean-up (fmpy simulate of the rotor: 7 of 10 runs). Loading them
    here avoids it (0 of 10).
    """
    try:
        import scipy.linalg.cython_blas  # noqa: F401
        import scipy.linalg.cython_lapack  # noqa: F401
    except ImportError:  # scipy absent: numba's BLAS support is absent too
        pass


def noop_get():
    """pythonfmu wants a getter per variable; the adapter's bulk methods bypass them."""
    return None


def noop_set(_value):
    """pythonfmu wants a setter per variable; the adapter's bulk methods bypass them."""
    return None


def resources_path(resources: str | None) -> Path | None:
    """The resources folder as a path (importers pass a path or a file:// URI)."""
    if not resources:
        return None
    if resources.startswith("file:"):
        parsed = urlparse(resources)
        return Path(unquote(parsed.path))
    return Path(resources)
