"""Time histories of a case: the rotor's (and the vortex core's) outputs sampled at every
communication point. Angles are radians in memory and degrees in
every file (column names end in ``_deg``). Summaries, writers and plots: orchestrator/results.py.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orchestrator.store import atomic_path

#: V's core-centre outputs, in the order of Recorder.core's second axis
CORE_PORTS = ("core_x", "core_y", "core_z")


class Recorder:
    """Pre-allocated time histories of the rotor (and vortex core) outputs.

    Call ``sample(master)`` at each communication point; the arrays grow in place up to
    ``capacity`` rows.
    """

    SCALARS = ("psi", "CT", "CQ", "beta0", "beta1c", "beta1s")

    def __init__(self, capacity: int, rotor: str, n_blades: int, vortex: str | None = None,
                 n_core: int = 0):
        self.rotor = rotor
        self.vortex = vortex
        self.n_blades = n_blades
        self.n_core = n_core if vortex else 0
        self.n = 0
        self.t = np.zeros(capacity)
        self.scalars = np.zeros((capacity, len(self.SCALARS)))
        self.beta = np.zeros((capacity, n_blades))
        self.zeta = np.zeros((capacity, n_blades))
        self.core = np.zeros((capacity, 3, self.n_core))  # [sample][x, y, z][station]
        #: core centres (x, y, z) when the vortex was introduced (``sample_core_origin``)
        self.core0 = np.zeros((3, self.n_core))

    @staticmethod
    def rotor_ports() -> list[str]:
        return list(Recorder.SCALARS) + ["beta", "zeta"]

    @staticmethod
    def vortex_ports() -> list[str]:
        return list(CORE_PORTS)

    def sample(self, master) -> None:
        i = self.n
        if i >= len(self.t):
            raise IndexError(f"Recorder: capacity {len(self.t)} exceeded")
        self.t[i] = master.t
        a = master.nodes[self.rotor].out_view
        for j, name in enumerate(self.SCALARS):
            self.scalars[i, j] = a[name][0]
        self.beta[i] = a["beta"]
        self.zeta[i] = a["zeta"]
        self._read_core(master, self.core[i])
        self.n += 1

    def sample_core_origin(self, master) -> None:
        """Record V's core centres as they are now (call right after the vortex is introduced):
        the origin of the displacements in the summary and the plot."""
        self._read_core(master, self.core0)

    def _read_core(self, master, out: np.ndarray) -> None:
        """V's core centres into out (3, n_core), if the master runs V."""
        if self.vortex and self.vortex in master.nodes:
            v = master.nodes[self.vortex].out_view
            for c, name in enumerate(CORE_PORTS):
                out[c] = v[name]

    def core_displacement(self) -> np.ndarray:
        """Core displacement from the origin, (n, 3, n_core): [:, 0] along x, 1 y, 2 z."""
        return self.core[:self.n] - self.core0[None]

    def channel(self, name: str) -> np.ndarray:
        return self.scalars[:self.n, self.SCALARS.index(name)]

    def columns(self) -> tuple[list[str], np.ndarray]:
        """Header and data for CSV (angles in degrees)."""
        n = self.n
        deg = np.degrees
        names = ["t", "psi_deg", "CT", "CQ", "beta0_deg", "beta1c_deg", "beta1s_deg"]
        cols = [self.t[:n], deg(self.channel("psi")), self.channel("CT"), self.channel("CQ"),
                deg(self.channel("beta0")), deg(self.channel("beta1c")),
                deg(self.channel("beta1s"))]
        for k in range(self.n_blades):
            names.append(f"beta_{k + 1}_deg")
            cols.append(deg(self.beta[:n, k]))
        for k in range(self.n_blades):
            names.append(f"zeta_{k + 1}_deg")
            cols.append(deg(self.zeta[:n, k]))
        for k in range(self.n_core):
            names += [f"core_x_{k + 1}", f"core_y_{k + 1}", f"core_z_{k + 1}"]
            cols += [self.core[:n, 0, k], self.core[:n, 1, k], self.core[:n, 2, k]]
        return names, np.column_stack(cols) if cols else np.zeros((n, 0))

    @classmethod
    def from_history(cls, h: dict[str, np.ndarray], t_intro: float) -> Recorder:
        """The inverse of ``columns``: a Recorder holding the samples of a history read back
        from its CSV (``figures.read_history``) after the vortex was introduced at
        ``t_intro``; its core origin is the first of them (one step after the introduction,
        as history.png takes it)."""
        keep = h["t"] > t_intro - 1e-9
        n = int(keep.sum())
        n_blades = sum(1 for k in h if k.startswith("beta_") and k.endswith("_deg"))
        n_core = sum(1 for k in h if k.startswith("core_x_"))
        rec = cls(n, "A", n_blades, "V" if n_core else None, n_core)
        rec.n = n
        rec.t[:] = h["t"][keep]
        for j, name in enumerate(cls.SCALARS):
            col = h[name] if name in ("CT", "CQ") else np.radians(h[f"{name}_deg"])
            rec.scalars[:, j] = col[keep]
        for k in range(n_blades):
            rec.beta[:, k] = np.radians(h[f"beta_{k + 1}_deg"][keep])
            rec.zeta[:, k] = np.radians(h[f"zeta_{k + 1}_deg"][keep])
        for k in range(n_core):
            for c, port in enumerate(CORE_PORTS):
                rec.core[:, c, k] = h[f"{port}_{k + 1}"][keep]
        if n:
            rec.core0[:] = rec.core[0]
        return rec

    def write_csv(self, path: Path) -> None:
        names, data = self.columns()
        write_table(path, names, data)


def write_table(path: Path, names: list[str], data: np.ndarray) -> None:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as f:
        f.write(",".join(names) + "\n")
        np.savetxt(f, data, delimiter=",", fmt="%.12e")
