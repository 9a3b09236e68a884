"""VTK ImageData writer (components/vtm/vtk.py): the file is parsed here independently (XML +
the raw appended block as the VTK XML format defines it) and must return the written values."""

from __future__ import annotations

import struct
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from components.vtm.grid import Grid
from components.vtm.vtk import write_vti


def read_vti(path):
    """Minimal independent reader of VTK XML ImageData with raw appended data, UInt64 headers."""
    raw = open(path, "rb").read()
    start = raw.index(b"<AppendedData")
    underscore = raw.index(b"_", raw.index(b">", start)) + 1
    end_tag = raw.rindex(b"</AppendedData>")
    xml_text = raw[:start] + b"<AppendedData/></VTKFile>"
    root = ET.fromstring(xml_text)
    assert root.get("type") == "ImageData" and root.get("byte_order") == "LittleEndian"
    assert root.get("header_type") == "UInt64"
    img = root.find("ImageData")
    ext = [int(v) for v in img.get("WholeExtent").split()]
    shape = (ext[1] - ext[0] + 1, ext[3] - ext[2] + 1, ext[5] - ext[4] + 1)
    origin = [float(v) for v in img.get("Origin").split()]
    spacing = [float(v) for v in img.get("Spacing").split()]
    blob = raw[underscore:end_tag]
    fields = {}
    for da in img.find("Piece").find("PointData"):
        off = int(da.get("offset"))
        nbytes = struct.unpack("<Q", blob[off:off + 8])[0]
        dt = {"Float32": "<f4", "Float64": "<f8"}[da.get("type")]
        ncomp = int(da.get("NumberOfComponents"))
        vals = np.frombuffer(blob[off + 8:off + 8 + nbytes], dtype=dt)
        # VTK order: component fastest, then x, then y, then z
        arr = vals.reshape(shape[2], shape[1], shape[0], ncomp).transpose(3, 2, 1, 0)
        fields[da.get("Name")] = arr[0] if ncomp == 1 else arr
    return shape, origin, spacing, fields


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_write_then_read_back(tmp_path, dtype):
    grid = Grid((-1.25, 0.5, 2.0), 0.125, (8, 9, 10))
    rng = np.random.default_rng(5)
    omega = rng.standard_normal((3, *grid.shape))
    # a field whose value encodes its own index, to catch any axis permutation
    i, j, k = np.meshgrid(*[np.arange(n) for n in grid.shape], indexing="ij")
    index = (100 * i + 10 * j + k).astype(float)
    path = write_vti(tmp_path / "w.vti", grid, {"omega": omega, "index": index}, dtype=dtype)
    shape, origin, spacing, fields = read_vti(path)
    assert shape == grid.shape
    # point data at the cell centres: the first point is the centre of cell (0, 0, 0)
    assert origin == [o + 0.5 * grid.h for o in grid.origin] and spacing == [grid.h] * 3
    assert np.array_equal(fields["index"], index)
    tol = 0.0 if dtype is np.float64 else 1e-7  # float32 rounding: relative 2^-24
    assert np.allclose(fields["omega"], omega, rtol=tol, atol=0.0)
    assert fields["omega"].shape == omega.shape


def test_rejects_bad_shape(tmp_path):
    grid = Grid((0.0, 0.0, 0.0), 1.0, (8, 8, 8))
    with pytest.raises(ValueError, match="omega"):
        write_vti(tmp_path / "x.vti", grid, {"omega": np.zeros((3, 8, 8, 9))})
    with pytest.raises(ValueError, match="dtype"):
        write_vti(tmp_path / "x.vti", grid, {"a": np.zeros((8, 8, 8))}, dtype=np.int32)


def test_vtk_reader_reads_it_if_available(tmp_path):
    # ParaView's own reader (vtkXMLImageDataReader) must see the same points and values
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy

    grid = Grid((0.25, -1.0, 3.0), 0.5, (8, 9, 10))
    f = np.arange(grid.n_cells, dtype=float).reshape(grid.shape)
    v = np.stack([f, 2 * f, -f])
    path = write_vti(tmp_path / "m.vti", grid, {"f": f, "v": v}, dtype=np.float64)
    reader = vtk.vtkXMLImageDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    img = reader.GetOutput()
    assert img.GetNumberOfPoints() == grid.n_cells
    assert img.GetDimensions() == tuple(grid.shape)
    assert np.allclose(img.GetSpacing(), grid.h)
    # VTK's point id is i + nx (j + ny k): x fastest
    got_f = vtk_to_numpy(img.GetPointData().GetArray("f"))
    assert np.array_equal(got_f, f.transpose(2, 1, 0).ravel())
    got_v = vtk_to_numpy(img.GetPointData().GetArray("v"))
    assert np.array_equal(got_v, v.transpose(3, 2, 1, 0).reshape(-1, 3))
    # point (i, j, k) is the centre of cell (i, j, k): origin + h (i + 1/2, ...)
    pid = 3 + grid.shape[0] * (4 + grid.shape[1] * 5)
    centre = img.GetPoint(pid)
    assert np.allclose(centre, np.asarray(grid.origin) + grid.h * (np.array([3, 4, 5]) + 0.5))
