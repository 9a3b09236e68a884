"""Atomic result files and the case store of a sweep (issue 12).

Every result file is written to a temporary name in its own folder and renamed over the final
name (``os.replace`` is atomic on POSIX), so a reader sees either the old file or the whole new
one, never half of it. A case is committed the same way as a folder: its files are written into
``.tmp-<key>-<pid>/`` and the folder is renamed to ``<name>-<key>/`` only when the last file is
complete; ``status.json`` inside it says whether it is done, failed or incomplete. Anything
under a ``.tmp-`` name is never trusted and is removed by the next sweep. One sweep writes to
a folder at a time (``folder_lock``): a second one would take the first one's staging folders
for stale and remove them under its running cases.

Layout of a sweep folder::

    run.json                     versions, FMUs and hashes, date, every resolved case
    summary.csv, summary.json    one row per case of the scenario (failure rows included)
    <name>-<key>/status.json     {"status": "done" | "failed" | "incomplete", ...}
    <name>-<key>/case.json       resolved configuration, trim, summary row (done cases; no
                                 summary for a case failed or stopped after the introduction)
    <name>-<key>/history.csv     time history (done cases; up to there for those)
    .progress/<key>.json         revolutions done of a running case
    .lock                        held by the sweep writing to the folder (folder_lock)
    trims/<trim key>.pkl         trimmed states (TrimStore; ``--trims`` puts them elsewhere)
"""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import shutil
import tempfile
from pathlib import Path

import numpy as np

from orchestrator.errors import UsageError


def _json_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    return str(o)


@contextlib.contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path`` (same suffix, so writers that infer the format
    from it work); on success it is renamed over ``path``, on failure removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".tmp-{path.stem}-", suffix=path.suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def atomic_write_json(path: str | Path, data) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, default=_json_default) + "\n")


def read_json(path: str | Path):
    """The JSON document at ``path``, or None when it is missing or not valid JSON."""
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


class CaseStore:
    """The committed cases of one sweep folder, addressed by case key."""

    def __init__(self, root: str | Path):
        self.root = Path(root)

    def folder(self, name: str, key: str) -> Path:
        return self.root / f"{name}-{key}"

    def status(self, name: str, key: str) -> dict | None:
        """``status.json`` of the committed case, or None when there is none."""
        return read_json(self.folder(name, key) / "status.json")

    def is_done(self, name: str, key: str) -> bool:
        st = self.status(name, key)
        return bool(st and st.get("status") == "done")

    def staging(self, key: str) -> Path:
        """A fresh private folder to write a case into before ``commit``."""
        self.root.mkdir(parents=True, exist_ok=True)
        return Path(tempfile.mkdtemp(prefix=f".tmp-{key}-{os.getpid()}-", dir=self.root))

    def commit(self, staging: Path, name: str, key: str, status: dict) -> Path:
        """Write ``status.json`` last, then rename the staging folder to the case folder,
        replacing an earlier failed or incomplete attempt."""
        atomic_write_json(staging / "status.json", status)
        final = self.folder(name, key)
        if final.exists():
            old = final.with_name(f".tmp-old-{final.name}-{os.getpid()}")
            os.replace(final, old)
            shutil.rmtree(old, ignore_errors=True)
        os.replace(staging, final)
        return final

    def progress_file(self, key: str) -> Path:
        return self.root / ".progress" / f"{key}.json"

    def clean_stale(self) -> list[str]:
        """Remove what an interrupted writer left (``.tmp-*`` entries, progress files)."""
        gone = []
        if not self.root.is_dir():
            return gone
        for p in self.root.glob(".tmp-*"):
            gone.append(p.name)
            if p.is_dir():
                shutil.rmtree(p, ignore_errors=True)
            else:
                with contextlib.suppress(FileNotFoundError):
                    p.unlink()
        shutil.rmtree(self.root / ".progress", ignore_errors=True)
        return gone


class TrimStore:
    """Trimmed states of trim systems by trim key (``<folder>/<trim key>.pkl``).

    The trim key hashes the code version, mu, the time and trim settings and every parameter
    the trim system depends on (orchestrator/sweep.py), and a case resumed from a stored trim
    gives bitwise the case trimmed in place (``test_resumed_trim_state_equals_fresh_trim``), so
    a stored trim can serve any sweep that asks for the same key: a resumed sweep, or another
    scenario whose trim systems and parameters are the same (``make paper``'s sweeps share one
    folder). Files are pickles written by this code for this code: read only folders you
    wrote yourself.
    """

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)

    @classmethod
    def of_sweep(cls, root: str | Path, folder: str | Path | None = None) -> TrimStore:
        """The store a sweep into ``root`` uses: ``folder`` (``--trims``) or ``root/trims``."""
        return cls(folder if folder is not None else Path(root) / "trims")

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.pkl"

    def load(self, key: str):
        """(trimmed, note): the stored ``protocol.Trimmed`` or None, and why not (None if there
        is simply no file). An unreadable or mislabelled file is ignored, not deleted: the
        trim runs again and its result replaces the file."""
        p = self.path(key)
        try:
            doc = pickle.loads(p.read_bytes())
        except FileNotFoundError:
            return None, None
        except Exception as exc:  # noqa: BLE001 - any damage means: trim again
            return None, f"stored trim {p} unreadable ({type(exc).__name__}: {exc}); trimmed again"
        if not isinstance(doc, dict) or doc.get("key") != key or "trimmed" not in doc:
            return None, f"stored trim {p} is not the trim of key {key}; trimmed again"
        return doc["trimmed"], None

    def save(self, key: str, trimmed) -> Path:
        p = self.path(key)
        with atomic_path(p) as tmp:
            tmp.write_bytes(pickle.dumps({"key": key, "trimmed": trimmed},
                                         protocol=pickle.HIGHEST_PROTOCOL))
        return p


@contextlib.contextmanager
def folder_lock(root: Path):
    """Hold ``root/.lock`` (an exclusive advisory lock, released when the process ends however
    it ends) for the duration; UsageError if another process holds it."""
    root.mkdir(parents=True, exist_ok=True)
    path = root / ".lock"
    with open(path, "a+") as f:
        try:
            import fcntl
        except ImportError:  # no advisory locks on this platform: nothing to hold
            yield
            return
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.seek(0)
            holder = f.read().strip() or "another process"
            raise UsageError(f"{str(root)!r}: {holder} is writing to this sweep folder; wait "
                             "for it to end, or give this sweep another --out (sweeps can share "
                             "their trims with --trims)") from None
        f.seek(0)
        f.truncate()
        f.write(f"sweep pid {os.getpid()}\n")
        f.flush()
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)

