"""Result types (windmill_fe.results): exact save/load round trips, dispatch by stored type,
derived quantities against hand-computed values, plots (Agg, labelled axes, no pyplot).

Round trips are asserted bit for bit (``==`` compares every field exactly, NaN equal to NaN,
dtypes included): the files are .npz arrays plus JSON with shortest-repr floats, so there is
no tolerance to give. Derived quantities use 1e-12 relative: a few floating-point operations
on O(1) numbers.
"""
from __future__ import annotations

import json
import zipfile
from dataclasses import fields

import numpy as np
import pytest
import scipy.sparse as sp
from matplotlib.figure import Figure

from windmill_fe.system.assembly import DofMap, LinearSystem, UnbalanceDofs
from windmill_fe.linear import campbell, frf, modal, unbalance_response
from windmill_fe.model import DOF_NAMES
from windmill_fe.results import (FORMAT_VERSION, FRF, Campbell, Modes, Result,
                                 UnbalanceResponse, damping_ratio, load_result, log_dec)

_CODE = {n: i for i, n in enumerate(DOF_NAMES)}


def jeffcott_system(c=0.02):
    """Disc (m = 1, Id = 1, Ip = 1.5) on springs (k = 1, kθ = 0.5), damping c, unbalance."""
    dofs = [(1, "uy"), (1, "uz"), (1, "ry"), (1, "rz")]
    keys = np.array([n * 8 + _CODE[d] for n, d in dofs])
    G = np.zeros((4, 4))
    G[2, 3], G[3, 2] = 1.5, -1.5
    S = lambda A: sp.csr_matrix(np.asarray(A, float))
    s = LinearSystem(DofMap(keys), S(np.diag([1, 1, 1, 1.0])), S(np.diag([c, c, 0, 0])),
                     S(np.diag([1, 1, 0.5, 0.5])), {"rotor": S(G)}, {"rotor": 1.0})
    s.unbalances.append(UnbalanceDofs(0, 1, 1e-3, 0.3, "rotor", 1.0))
    s.outputs["disc"] = (0, 1)
    s.outputs["tilt"] = (2,)
    return s


@pytest.fixture(scope="module")
def results():
    s = jeffcott_system()
    return {
        "Modes": modal(s, 0.7, 4),
        "Campbell": campbell(s, np.linspace(0, 1.5, 16), 4, engine_orders=(1.0, 0.5)),
        "UnbalanceResponse": unbalance_response(s, np.linspace(0, 2, 41),
                                                outputs=["disc", "tilt", (1, "rz")]),
        "FRF": frf(s, [(1, "uy"), (1, "ry")], [(1, "uy"), (1, "uz")], np.linspace(0, 0.5, 51),
                   speed=0.7, kind="mobility"),
    }


def synthetic():
    """Results with awkward values: NaN, inf, complex, unicode, None, empty lists."""
    lam = np.array([-0.1 + 2j, np.nan + 1j * np.nan, -1e-300 + 3e300j])
    return [
        Modes(speed=1 / 3, eigenvalues=lam, shapes=np.arange(9).reshape(3, 3) * (1 + 1j),
              dofs=[(1, "uy"), (1, "uz"), (2, "ry")], whirl=["forward", "none", "backward"],
              whirl_index=np.array([1.0, np.nan, -1.0]), n_rigid=2, node_x=None),
        Campbell(speeds=np.array([0.0, 0.1]), eigenvalues=lam[:2][None, :].repeat(2, 0),
                 whirl=np.array([["none", "forward"], ["backward", "none"]]),
                 mac=np.array([[1.0, 1.0], [0.5, np.inf]]), engine_orders=[1.0, 0.5],
                 critical_speeds=[{"mode": 0, "engine_order": 1.0, "speed_rad_s": 0.1 + 1e-17,
                                   "speed_rpm": 1 / 7, "frequency_hz": 2.0 ** -40,
                                   "whirl": "forward"}]),
        UnbalanceResponse(speeds=np.array([1.0]), Y=np.array([[1 + 2j, 3j]]),
                          Z=np.array([[np.nan + 0j, -1j]]), output_names=["ä Ω", "n"],
                          output_dofs=[[(3, "ux")], [(4, "uy"), (4, "uz")]], ratio=1.8,
                          spool="hp"),
        FRF(frequencies=np.array([0.0, 1.5]), H=np.ones((2, 1, 1), complex) * (1 - 1j),
            kind="accelerance", inputs=[(1, "uy")], outputs=[(2, "rz")], method="modal",
            speed=12.5),
        Campbell(speeds=np.zeros(0), eigenvalues=np.zeros((0, 0), complex),
                 whirl=np.zeros((0, 0), "<U8"), mac=np.zeros((0, 0))),
    ]


# ============================================================================ save / load

@pytest.mark.parametrize("name", ["Modes", "Campbell", "UnbalanceResponse", "FRF"])
def test_round_trip_exact_solver_results(results, name, tmp_path):
    r = results[name]
    assert type(r).__name__ == name
    path = r.save(tmp_path / f"{name}.npz")
    back = type(r).load(path)
    assert back == r
    assert load_result(path) == r
    for f in (x.name for x in fields(r)):
        a, b = getattr(r, f), getattr(back, f)
        if isinstance(a, np.ndarray):
            assert a.dtype == b.dtype and a.shape == b.shape, f
            assert np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"), f
        else:
            assert type(a) is type(b) or a is None, f
            assert a == b, f


@pytest.mark.parametrize("r", synthetic(), ids=lambda r: type(r).__name__)
def test_round_trip_exact_awkward_values(r, tmp_path):
    path = r.save(tmp_path / "r.npz")
    back = load_result(path)
    assert type(back) is type(r) and back == r
    if isinstance(r, Modes):
        assert back.dofs == [(1, "uy"), (1, "uz"), (2, "ry")]
        assert all(isinstance(d, tuple) for d in back.dofs)
        assert back.node_x is None and back.speed == 1 / 3
    if isinstance(r, UnbalanceResponse):
        assert back.output_dofs == [[(3, "ux")], [(4, "uy"), (4, "uz")]]
        assert back.output_names[0] == "ä Ω"


def test_file_is_npz_with_json_metadata_and_version(results, tmp_path):
    path = results["Modes"].save(tmp_path / "m.npz")
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
    assert "__meta__.npy" in names and "a_eigenvalues.npy" in names
    with np.load(path, allow_pickle=False) as z:
        doc = json.loads(z["__meta__"].tobytes().decode())
    assert doc["format"] == "windmill_fe.result" and doc["format_version"] == FORMAT_VERSION
    assert doc["type"] == "Modes"
    assert doc["fields"]["whirl"] == list(results["Modes"].whirl)


def test_load_errors(results, tmp_path):
    path = results["Campbell"].save(tmp_path / "c.npz")
    with pytest.raises(ValueError, match="holds a Campbell result, not a Modes"):
        Modes.load(path)
    bad = tmp_path / "plain.npz"
    np.savez(bad, x=np.zeros(3))
    with pytest.raises(ValueError, match="not a windmill_fe result"):
        load_result(bad)
    txt = tmp_path / "t.npz"
    txt.write_text("hello")
    with pytest.raises(ValueError, match="not a windmill_fe result"):
        load_result(txt)
    # a newer format version is refused with a clear message
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    doc = json.loads(arrays["__meta__"].tobytes().decode())
    doc["format_version"] = FORMAT_VERSION + 1
    arrays["__meta__"] = np.frombuffer(json.dumps(doc).encode(), np.uint8)
    newer = tmp_path / "newer.npz"
    np.savez(newer, **arrays)
    with pytest.raises(ValueError, match="newer than"):
        load_result(newer)


def test_equality_is_exact():
    a = synthetic()[0]
    b = Modes(**{f.name: getattr(a, f.name) for f in fields(a)})
    assert a == b
    b.eigenvalues = a.eigenvalues.copy()
    b.eigenvalues[0] += 1e-15
    assert a != b


# ============================================================================ derived values

def test_modes_quantities_and_to_dict():
    z, wn = 0.2, 10.0
    lam = np.array([-z * wn + 1j * wn * np.sqrt(1 - z * z)])
    m = Modes(speed=0.0, eigenvalues=lam, shapes=np.ones((2, 1), complex),
              dofs=[(1, "uy"), (1, "uz")], whirl=["none"], whirl_index=np.array([0.0]))
    np.testing.assert_allclose(m.damping_ratio, z, rtol=1e-12)
    np.testing.assert_allclose(m.natural_frequency_hz, wn / (2 * np.pi), rtol=1e-12)
    np.testing.assert_allclose(m.frequency_hz, wn * np.sqrt(1 - z * z) / (2 * np.pi), rtol=1e-12)
    np.testing.assert_allclose(m.log_dec, 2 * np.pi * z / np.sqrt(1 - z * z), rtol=1e-12)
    d = m.to_dict()
    assert set(d) == {"frequency_hz", "damping_ratio", "log_dec", "whirl"}
    assert d["whirl"] == ["none"] and isinstance(d["frequency_hz"][0], float)
    json.dumps(d)
    # log dec of an overdamped / unstable mode
    assert log_dec(np.array([-1.0 + 0j]))[0] == np.inf
    assert damping_ratio(np.array([0.1 + 1j]))[0] < 0 and log_dec(np.array([0.1 + 1j]))[0] < 0


def test_unbalance_orbit_quantities():
    """Ellipse y = a cos(ωt − ψ-rotated): Y, Z of a (semi-axes a, b) ellipse inclined by ψ,
    forward; semi-axes, inclination and whirl recovered, and orbit() samples reach them."""
    a, b, psi = 3.0, 1.0, 0.4
    # r(t) = e^{iψ}(a cos t + i b sin t) = r+ e^{it} + r- e^{-it}: r+ = e^{iψ}(a+b)/2,
    # r- = e^{iψ}(a−b)/2; Y = r+ + conj(r-), Z = (r+ − conj(r-)) / i
    rp, rm = np.exp(1j * psi) * (a + b) / 2, np.exp(1j * psi) * (a - b) / 2
    Y, Z = rp + np.conj(rm), (rp - np.conj(rm)) / 1j
    r = UnbalanceResponse(speeds=np.array([1.0, 2.0]), Y=np.array([[Y], [np.conj(Y)]]),
                          Z=np.array([[Z], [np.conj(Z)]]), output_names=["p"],
                          output_dofs=[[(1, "uy"), (1, "uz")]])
    np.testing.assert_allclose(r.forward[0, 0], rp, rtol=1e-12)
    np.testing.assert_allclose(r.backward[0, 0], rm, rtol=1e-12)
    np.testing.assert_allclose(r.semi_major[:, 0], a, rtol=1e-12)
    np.testing.assert_allclose(r.semi_minor[:, 0], b, rtol=1e-12)
    np.testing.assert_allclose(r.inclination[0, 0], psi, rtol=1e-12)
    np.testing.assert_allclose(r.inclination[1, 0], psi, rtol=1e-12)  # same ellipse, reversed
    assert r.whirl[0, 0] == "forward" and r.whirl[1, 0] == "backward"
    y, z = r.orbit("p", n=2001)
    rad = np.hypot(y[0], z[0])
    np.testing.assert_allclose([rad.max(), rad.min()], [a, b], rtol=1e-5)
    k = np.argmax(rad)
    np.testing.assert_allclose(np.mod(np.arctan2(z[0, k], y[0, k]), np.pi), psi, atol=2e-3)
    assert r.amplitude("p") is not None
    np.testing.assert_allclose(r.amplitude("p"), a, rtol=1e-12)
    np.testing.assert_allclose(r.amplitude("p", "y"), abs(Y), rtol=1e-12)
    np.testing.assert_allclose(r.phase("p", "z")[0], np.angle(Z), rtol=1e-12)
    assert r.complex_amplitude("p").shape == (2, 2)
    with pytest.raises(ValueError, match="unknown output 'q'"):
        r.amplitude("q")


def test_frf_kind_conversions():
    f = np.array([0.0, 1.0, 2.0])
    H = np.array([1.0, 2.0 - 1j, 0.5j])[:, None, None]
    r = FRF(frequencies=f, H=H, kind="receptance", inputs=[(1, "uy")], outputs=[(1, "uy")])
    w = 2 * np.pi * f
    np.testing.assert_allclose(r.mobility().H[:, 0, 0], 1j * w * H[:, 0, 0], rtol=1e-12)
    np.testing.assert_allclose(r.accelerance().H[:, 0, 0], -(w ** 2) * H[:, 0, 0], rtol=1e-12)
    back = r.accelerance().receptance()
    np.testing.assert_allclose(back.H[1:], H[1:], rtol=1e-12)
    assert not np.isfinite(back.H[0, 0, 0])  # 0 Hz: no way back from accelerance
    assert r.mobility().kind == "mobility"
    np.testing.assert_allclose(r((1, "uy"), (1, "uy")), H[:, 0, 0])
    with pytest.raises(ValueError, match="kind"):
        r.to("compliance")


# ============================================================================ plots

def _labelled(fig):
    axes = fig.get_axes()
    assert axes
    assert any(ax.get_xlabel() for ax in axes) and all(ax.get_ylabel() for ax in axes)
    fig.canvas.draw()  # renders on Agg without a display


@pytest.mark.parametrize("name", ["Modes", "Campbell", "UnbalanceResponse", "FRF"])
def test_plot_returns_labelled_figure(results, name):
    import matplotlib
    before = matplotlib.get_backend()
    fig = results[name].plot()
    assert isinstance(fig, Figure)
    _labelled(fig)
    assert matplotlib.get_backend() == before  # no global backend switch
    import sys
    if "matplotlib.pyplot" in sys.modules:  # imported by someone else: no figure left open
        import matplotlib.pyplot as plt
        assert fig.number not in plt.get_fignums() if hasattr(fig, "number") else True


def test_plot_labels_and_axes(results):
    fig = results["Campbell"].plot()
    ax = fig.get_axes()[0]
    assert ax.get_xlabel() == "Speed [rpm]" and ax.get_ylabel() == "Frequency [Hz]"
    fig = results["FRF"].plot(db=True)
    assert "dB" in fig.get_axes()[0].get_ylabel()
    assert fig.get_axes()[-1].get_xlabel() == "Frequency [Hz]"
    fig = results["UnbalanceResponse"].plot()
    assert fig.get_axes()[0].get_yscale() == "log"
    assert fig.get_axes()[-1].get_xlabel() == "Speed [rpm]"
    fig = results["Modes"].plot(part="abs")
    assert fig.get_axes()[0].get_xlabel() in ("x [m]", "node")


def test_plot_into_given_axes(results):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    fig = Figure()
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    assert results["Campbell"].plot(ax=ax) is fig
    fig2 = Figure()
    FigureCanvasAgg(fig2)
    a1, a2 = fig2.subplots(2, 1)
    assert results["FRF"].plot(ax=[a1, a2]) is fig2
    assert a2.get_ylabel() == "phase [deg]"


def test_result_base_registry():
    for cls in (Modes, Campbell, UnbalanceResponse, FRF):
        assert issubclass(cls, Result)
