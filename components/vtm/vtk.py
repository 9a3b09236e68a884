"""VTK ImageData (.vti) output of cell-centred grid fields, for ParaView.

The file is VTK XML ImageData, version 1.0, little endian, UInt64 block headers, with the data in
one raw appended block. Every array is PointData on the lattice of the grid's cell centres
(``Origin`` is the centre of cell (0, 0, 0), ``WholeExtent`` is 0..n-1 per axis), so ParaView's
contour, glyph and stream-tracer filters work on the file as it is, with no cell-to-point
averaging that would smear the cell values. VTK orders points with x fastest, so a
(3, nx, ny, nz) field is written as its transpose (nz, ny, nx, 3): components interleaved, then i,
then j, then k.
"""

from __future__ import annotations

import os
import struct
from xml.sax.saxutils import quoteattr

import numpy as np

from components.vtm.grid import Grid

_VTK_TYPES = {np.dtype(np.float32): "Float32", np.dtype(np.float64): "Float64"}


def _as_vtk_block(name: str, arr, grid: Grid, dtype) -> tuple[np.ndarray, int]:
    a = np.asarray(arr)
    if a.shape == tuple(grid.shape):
        ncomp = 1
        data = a.transpose(2, 1, 0)
    elif a.ndim == 4 and a.shape[1:] == tuple(grid.shape):
        ncomp = a.shape[0]
        data = a.transpose(3, 2, 1, 0)
    else:
        raise ValueError(f"vtk.write_vti: field {name!r} has shape {a.shape}; expected "
                         f"{tuple(grid.shape)} or (ncomp, {', '.join(map(str, grid.shape))})")
    return np.ascontiguousarray(data, dtype=np.dtype(dtype).newbyteorder("<")), ncomp


def write_vti(path, grid: Grid, fields: dict[str, np.ndarray], dtype=np.float32) -> str:
    """Write the cell fields (name -> (nx, ny, nz) scalar or (ncomp, nx, ny, nz) vector) to a
    .vti file that ParaView opens, as point data at the cell centres. dtype: numpy float32
    (default, half the size) or float64. Returns the path written."""
    dt = np.dtype(dtype)
    if dt not in _VTK_TYPES:
        raise ValueError(f"vtk.write_vti: dtype={dt} must be float32 or float64")
    if not fields:
        raise ValueError("vtk.write_vti: fields is empty; nothing to write")
    blocks = []
    offset = 0
    arrays_xml = []
    for name, arr in fields.items():
        data, ncomp = _as_vtk_block(name, arr, grid, dt)
        raw = data.tobytes()
        arrays_xml.append(
            f'        <DataArray type="{_VTK_TYPES[dt]}" Name={quoteattr(str(name))} '
            f'NumberOfComponents="{ncomp}" format="appended" offset="{offset}"/>')
        blocks.append(struct.pack("<Q", len(raw)) + raw)
        offset += 8 + len(raw)
    nx, ny, nz = grid.shape
    h = grid.h
    ox, oy, oz = (float(o) + 0.5 * h for o in grid.origin)
    extent = f"0 {nx - 1} 0 {ny - 1} 0 {nz - 1}"
    header = "\n".join([
        '<?xml version="1.0"?>',
        '<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" '
        'header_type="UInt64">',
        f'  <ImageData WholeExtent="{extent}" Origin="{ox!r} {oy!r} {oz!r}" '
        f'Spacing="{h!r} {h!r} {h!r}" Direction="1 0 0 0 1 0 0 0 1">',
        f'    <Piece Extent="{extent}">',
        f'      <PointData Scalars={quoteattr(str(next(iter(fields))))}>',
        *arrays_xml,
        '      </PointData>',
        '      <CellData>',
        '      </CellData>',
        '    </Piece>',
        '  </ImageData>',
        '  <AppendedData encoding="raw">',
        '   _',
    ])
    path = os.fspath(path)
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        for b in blocks:
            f.write(b)
        f.write(b"\n  </AppendedData>\n</VTKFile>\n")
    return path
