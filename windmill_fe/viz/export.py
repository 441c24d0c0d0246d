"""ParaView export through meshio: the FE model, mode shapes and response time series.

Mesh. Points are the model's nodes (sorted by id, point data ``node_id``); cells are ``line``
cells for two-node elements (beams, links) and ``vertex`` cells for one-node elements (discs,
point masses, supports).

Mode shapes (:func:`export_modes`, ``.vtu`` or ``.xdmf``): per mode k (1-based in the names)
four point-data arrays (n_nodes, 3) in SI units: ``mode{k}_displacement_real`` /
``_imag`` (ux, uy, uz) and ``mode{k}_rotation_real`` / ``_imag`` (rx, ry, rz) of the
normalised complex shape φ_k (q(t) = Re(φ e^{λt})); DOFs the system does not keep
(constrained, unused) are 0 (frequencies and damping stay in the Modes result). ParaView's "Warp By Vector" on a displacement array
shows the shape.

Time series (:func:`export_response`, ``.xdmf``): a TimeHistory (or the one period of a
PeriodicSolution) as an XDMF temporal collection with ``displacement`` and ``rotation`` point
data [m, rad] at each stored time [s].

Files are written exactly (VTU: binary float64; XDMF: XML with 17 significant digits, so the
arrays read back bit for bit). XDMF goes through meshio's time-series writer (a static model or
mode file is one step at t = 0), which needs no HDF5 library (h5py is not installed here;
meshio's static XDMF reader/writer import it): read it back with :func:`read_xdmf` /
:func:`read_response` (meshio.xdmf.TimeSeriesReader). XDMF grids carry one cell type: the line
cells (beams, two-node links), or the vertices when there are no lines.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from windmill_fe.model import DOF_NAMES

_CODE = {n: i for i, n in enumerate(DOF_NAMES)}


def model_mesh(model):
    """The model as a :class:`meshio.Mesh` (points = nodes; line and vertex cells)."""
    import meshio
    ids = np.array(sorted(model.nodes), np.int64)
    if not len(ids):
        raise ValueError(f"model {model.name!r} has no nodes to export")
    pos = {int(n): i for i, n in enumerate(ids)}
    points = np.array([model.nodes[int(n)].xyz for n in ids], float)
    lines, verts = [], []
    for el in model.elements:
        nodes = [n for n in getattr(el, "nodes", ()) if n in pos]
        if len(nodes) == 1:
            verts.append([pos[nodes[0]]])
        elif len(nodes) == 2:
            lines.append([pos[nodes[0]], pos[nodes[1]]])
    cells = []
    if lines:
        cells.append(meshio.CellBlock("line", np.array(lines, np.int64)))
    if verts:
        cells.append(meshio.CellBlock("vertex", np.array(verts, np.int64)))
    if not cells:
        cells.append(meshio.CellBlock("vertex", np.arange(len(ids))[:, None]))
    return meshio.Mesh(points, cells, point_data={"node_id": ids.astype(np.int64)})


def nodal(model, labels, values) -> np.ndarray:
    """Values on (node, DOF) labels -> (n_nodes, 6, ...) array over the model's nodes (sorted
    ids) and ux..rz; absent DOFs 0."""
    ids = np.array(sorted(model.nodes), np.int64)
    values = np.asarray(values)
    out = np.zeros((len(ids), 6) + values.shape[1:], values.dtype)
    if not len(labels):
        return out
    node = np.array([int(n) for n, _ in labels], np.int64)
    code = np.array([_CODE[str(d)] for _, d in labels], np.int64)
    i = np.searchsorted(ids, node)
    ok = (i < len(ids)) & (ids[np.minimum(i, len(ids) - 1)] == node)
    out[i[ok], code[ok]] = values[ok]
    return out


def _suffix(filename, allowed):
    path = Path(filename)
    ext = path.suffix.lower()
    if ext not in allowed:
        raise ValueError(f"{path}: unsupported export format {ext or '(none)'!r}; expected "
                         f"{' or '.join(allowed)}")
    return path, ext


def _xdmf_cells(mesh):
    """The one cell block an XDMF grid gets: the line cells (beams, links), else vertices
    (meshio's XDMF writers mishandle mixed line/vertex topologies)."""
    blocks = {c.type: c for c in mesh.cells}
    return [blocks["line"]] if "line" in blocks else [blocks["vertex"]]


def _write_xdmf(path, mesh):
    """XDMF with XML data through meshio's time-series writer, as one step at t = 0 (meshio's
    static XDMF writer and reader import h5py even for XML data; the time-series ones do not).
    Read back with :func:`read_xdmf`."""
    import meshio
    with meshio.xdmf.TimeSeriesWriter(path, data_format="XML") as w:
        w.write_points_cells(np.asarray(mesh.points, float), _xdmf_cells(mesh))
        w.write_data(0.0, point_data={k: np.ascontiguousarray(v)
                                      for k, v in mesh.point_data.items()})
    return path


def read_xdmf(filename):
    """(points, cells, point data of the first step) of an XDMF file written here."""
    import meshio
    with meshio.xdmf.TimeSeriesReader(filename) as r:
        points, cells = r.read_points_cells()
        _, pd, _ = r.read_data(0)
    return points, cells, pd


def _write(mesh, path, ext):
    """Write ``mesh`` to ``path`` (.vtu or XML .xdmf, one self-contained file) atomically."""
    import meshio

    from windmill_fe.io.atomic import atomic_path
    with atomic_path(path) as tmp:
        if ext == ".vtu":
            meshio.write(tmp, mesh, file_format="vtu", binary=True)
        else:
            _write_xdmf(tmp, mesh)
    return path


def export_model(model, filename) -> Path:
    """Write the model mesh to ``filename`` (.vtu or .xdmf)."""
    path, ext = _suffix(filename, (".vtu", ".xdmf"))
    return _write(model_mesh(model), path, ext)


def mode_array_names(k: int) -> dict[str, str]:
    """Names of the point-data arrays of mode index k (0-based)."""
    return {f"{q}_{p}": f"mode{k + 1}_{q}_{p}" for q in ("displacement", "rotation")
            for p in ("real", "imag")}


def export_modes(modes, model, filename, modes_to_write=None) -> Path:
    """Write mode shapes (all, or the 0-based indices ``modes_to_write``) as point data on the
    model mesh to ``filename`` (.vtu or .xdmf)."""
    path, ext = _suffix(filename, (".vtu", ".xdmf"))
    mesh = model_mesh(model)
    ks = range(modes.n_modes) if modes_to_write is None else [int(k) for k in modes_to_write]
    bad = [k for k in ks if not 0 <= k < modes.n_modes]
    if bad:
        raise ValueError(f"modes {bad} out of range (the result has {modes.n_modes})")
    labels = [tuple(d) for d in modes.dofs]
    shapes = nodal(model, labels, np.asarray(modes.shapes)[:, list(ks)])   # (n, 6, n_k)
    for j, k in enumerate(ks):
        names = mode_array_names(k)
        for q, sl in (("displacement", slice(0, 3)), ("rotation", slice(3, 6))):
            mesh.point_data[names[f"{q}_real"]] = np.ascontiguousarray(shapes[:, sl, j].real)
            mesh.point_data[names[f"{q}_imag"]] = np.ascontiguousarray(shapes[:, sl, j].imag)
    return _write(mesh, path, ext)


def response_states(result, system=None):
    """(labels, t, q) of a TimeHistory or PeriodicSolution (q: (n_rows, n_t))."""
    if hasattr(result, "dof_labels"):
        return [tuple(x) for x in result.dof_labels], np.asarray(result.t, float), \
            np.asarray(result.q, float)
    if hasattr(result, "nu") and hasattr(result, "q"):
        if system is None:
            raise ValueError("a PeriodicSolution holds the DOFs of its system: pass system= "
                             "(or the model, to assemble it)")
        return list(system.dofs), np.asarray(result.t, float), np.asarray(result.q, float)
    raise ValueError(f"a response time series is a TimeHistory or PeriodicSolution, not "
                     f"{type(result).__name__}")


def export_response(result, model, filename, system=None) -> Path:
    """Write a TimeHistory / PeriodicSolution to an XDMF time series ``filename`` (.xdmf):
    ``displacement`` and ``rotation`` point data at every stored time."""
    import meshio
    path, _ = _suffix(filename, (".xdmf",))
    if system is None and not hasattr(result, "dof_labels"):
        from windmill_fe.system.assembly import assemble
        system = assemble(model)
    labels, t, q = response_states(result, system)
    mesh = model_mesh(model)
    per_node = nodal(model, labels, q)                                  # (n, 6, n_t)
    from windmill_fe.io.atomic import atomic_path
    with atomic_path(path) as tmp, meshio.xdmf.TimeSeriesWriter(tmp, data_format="XML") as w:
        w.write_points_cells(mesh.points, _xdmf_cells(mesh))
        for j, tj in enumerate(t):
            w.write_data(float(tj), point_data={
                "displacement": np.ascontiguousarray(per_node[:, 0:3, j]),
                "rotation": np.ascontiguousarray(per_node[:, 3:6, j])})
    return path


def read_response(filename):
    """(times, list of point-data dicts, points) of an XDMF time series (for checks)."""
    import meshio
    times, data = [], []
    with meshio.xdmf.TimeSeriesReader(filename) as r:
        points, cells = r.read_points_cells()
        for k in range(r.num_steps):
            t, pd, _ = r.read_data(k)
            times.append(t)
            data.append(pd)
    return np.array(times), data, points


__all__ = ["model_mesh", "export_model", "export_modes", "export_response", "read_response",
           "mode_array_names", "nodal", "read_xdmf"]
