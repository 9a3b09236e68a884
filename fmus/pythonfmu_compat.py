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
3. **Abort at process exit** ("corrupted double-linked list"): pythonfmu's C library cleans up
   in its destructor after the interpreter is gone (:func:`finalize_wrapper_before_exit`).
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

import atexit
import ctypes
import os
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


def finalize_wrapper_before_exit(resources: Path | None, model_identifier: str) -> None:
    """Run pythonfmu's library clean-up while Python is alive (an ``atexit`` hook), not in
    the C library destructor after Python has gone.

    Measured (fmpy simulate of the Rotor, 8 runs each, bundled BLAS not loaded in advance):
    the importer aborted at exit with "corrupted double-linked list" (exit 134) in 7 of 8 runs.
    The heap is intact at the end of the importer's script (``malloc_trim`` succeeds there) and
    corrupt when libgfortran's destructor runs in ``_dl_fini`` (``malloc_trim`` aborts at the
    entry of ``_gfortrani_close_units``); the only other destructor in between that touches
    the FMU is pythonfmu's own ``onLibraryUnload`` → ``finalizePythonInterpreter`` (the binary
    stays loaded after fmi2FreeInstance/dlclose: its helper thread holds it), which tears down
    its ``PyState`` after the interpreter was finalised. Calling ``finalizePythonInterpreter``
    from Python before exit: 0 of 8 aborts (then the destructor has nothing left to do).
    Thread counts do not matter (OPENBLAS/NUMBA/OMP_NUM_THREADS=1: still 3 of 5 aborts). The
    earlier workaround (loading scipy's BLAS before the first FMI call: 0 of 30, 20 of 20
    without it) only moved the heap layout.
    """
    if resources is None or not sys.platform.startswith("linux"):
        return  # Windows runs the clean-up from DllMain, macOS is not built by pythonfmu 0.7
    binary = (resources.parent / "binaries" / "linux64" / f"{model_identifier}.so").resolve()
    if str(binary) in _FINALIZE_AT_EXIT:
        return
    _FINALIZE_AT_EXIT.add(str(binary))
    atexit.register(_finalize_wrapper, str(binary))


_FINALIZE_AT_EXIT: set[str] = set()


def _finalize_wrapper(binary: str) -> None:
    try:  # RTLD_NOLOAD: only the copy already loaded (its file may be deleted by now)
        lib = ctypes.CDLL(binary, mode=os.RTLD_NOLOAD | os.RTLD_LAZY)
        lib.finalizePythonInterpreter()
    except (OSError, AttributeError):
        pass  # not loaded (any more), or a pythonfmu without the function: nothing to do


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
