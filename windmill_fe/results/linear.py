"""Result types of the linear analyses: :class:`Modes`, :class:`Campbell`,
:class:`UnbalanceResponse`, :class:`FRF` and the modal quantities of complex eigenvalues.

Conventions (ARCHITECTURE.md): x is the spin axis; a lateral displacement is r = uy + i uz.
Eigenvalues λ [rad/s] are those of λ²M + λ(C + ΩG) + K = 0; a mode is
q(t) = Re(φ e^{λt}). A harmonic amplitude X means x(t) = Re(X e^{iωt}).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Sequence

import numpy as np

from windmill_fe.results.base import Result, dofs_from_json, plotting

# ============================================================================ modal quantities

def frequency_hz(lam) -> np.ndarray:
    """Damped natural frequency Im λ / 2π [Hz]."""
    return np.asarray(lam).imag / (2 * np.pi)


def natural_frequency_hz(lam) -> np.ndarray:
    """Undamped natural frequency |λ| / 2π [Hz]."""
    return np.abs(np.asarray(lam)) / (2 * np.pi)


def damping_ratio(lam) -> np.ndarray:
    """ζ = −Re λ / |λ| (NaN for λ = 0)."""
    lam = np.asarray(lam)
    a = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(a > 0, -lam.real / np.where(a > 0, a, 1.0), np.nan)


def log_dec(lam) -> np.ndarray:
    """Logarithmic decrement δ = 2πζ / sqrt(1 − ζ²) = −2π Re λ / Im λ (inf for |ζ| ≥ 1)."""
    z = damping_ratio(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.sqrt(np.clip(1 - z * z, 0.0, None))
        return np.where(s > 0, 2 * np.pi * z / np.where(s > 0, s, 1.0), np.copysign(np.inf, z))


# ============================================================================ Modes

def _of_eigenvalues(quantity, doc: str) -> property:
    """A property: ``quantity`` (one of the functions above) of the result's eigenvalues."""
    return property(lambda self: quantity(self.eigenvalues), doc=doc)


class EigenvalueMixin:
    """Modal quantities of a result holding complex ``eigenvalues`` λ_k [rad/s] (Im λ > 0)."""

    eigenvalues: np.ndarray

    @property
    def n_modes(self) -> int:
        return len(self.eigenvalues)

    def __len__(self) -> int:
        return self.n_modes

    frequency_hz = _of_eigenvalues(frequency_hz, "Damped natural frequencies Im λ / 2π [Hz].")
    natural_frequency_hz = _of_eigenvalues(natural_frequency_hz,
                                           "Undamped natural frequencies |λ| / 2π [Hz].")
    damping_ratio = _of_eigenvalues(damping_ratio, "ζ = −Re λ / |λ|.")
    log_dec = _of_eigenvalues(log_dec, "Logarithmic decrement 2π ζ / sqrt(1 − ζ²).")


@dataclass(eq=False)
class Modes(EigenvalueMixin, Result):
    """Damped modes at one speed.

    ``eigenvalues`` λ_k [rad/s] (Im λ > 0 first, sorted by Im λ; overdamped real ones after,
    only when asked for); ``shapes`` (n_dof, n_modes) complex displacement parts φ_k,
    normalised so that the largest translational component is 1 (real); ``dofs`` the (node,
    DOF) of each row; ``whirl`` "forward" | "backward" | "none" per mode and ``whirl_index``
    (S_f − S_b)/(S_f + S_b) ∈ [−1, 1] with S_f = Σ|φ_uy + iφ_uz|², S_b = Σ|φ_uy − iφ_uz|²
    over the nodes (NaN if no lateral pair moves); ``n_rigid`` rigid-body modes dropped;
    ``node_x`` the axial coordinate [m] of each row's node (for plots; node ids if unknown).
    """

    speed: float
    eigenvalues: np.ndarray
    shapes: np.ndarray
    dofs: list
    whirl: list
    whirl_index: np.ndarray
    n_rigid: int = 0
    node_x: np.ndarray | None = None
    method: str = "dense"

    _arrays: ClassVar = ("eigenvalues", "shapes", "whirl_index", "node_x")
    _decode: ClassVar = {"dofs": dofs_from_json}


    def to_dict(self) -> dict:
        """``{"frequency_hz": [...], "damping_ratio": [...], "log_dec": [...], "whirl": [...]}``,
        one entry per mode (plain Python values, JSON-ready)."""
        return {"frequency_hz": [float(v) for v in self.frequency_hz],
                "damping_ratio": [float(v) for v in self.damping_ratio],
                "log_dec": [float(v) for v in self.log_dec],
                "whirl": [str(w) for w in self.whirl]}

    def shape(self, k: int, dof: str) -> tuple[np.ndarray, np.ndarray]:
        """(node_x, φ) of mode ``k`` on one DOF name, sorted by x (then node id)."""
        rows = np.array([i for i, (_, d) in enumerate(self.dofs) if d == dof], dtype=int)
        x = (np.asarray(self.node_x, float)[rows] if self.node_x is not None
             else np.array([self.dofs[i][0] for i in rows], float))
        o = np.argsort(x, kind="stable")  # rows are in node order: ties keep node order
        return x[o], self.shapes[rows[o], k]

    def plot(self, ax=None, modes: Sequence[int] | None = None, part: str = "real", **kw):
        """Mode shapes: uy (solid) and uz (dashed) along x for ``modes`` (default: the first
        six). ``part``: "real", "imag" or "abs" of the normalised complex shape
        (:func:`windmill_fe.viz.plots.mode_shapes`)."""
        mode_shapes = plotting('mode_shapes')
        return mode_shapes(self, ax=ax, which=modes, part=part, **kw)


# ============================================================================ Campbell

@dataclass(eq=False)
class Campbell(EigenvalueMixin, Result):
    """Campbell diagram: modes tracked over speed by MAC.

    ``eigenvalues`` (n_speeds, n_modes): column k follows one mode (tracked, not sorted);
    ``whirl`` (n_speeds, n_modes) strings; ``mac`` (n_speeds, n_modes) the MAC of each tracked
    shape with the previous speed's (1 at the first speed); ``critical_speeds`` a list of dicts
    ``{mode, engine_order, speed_rad_s, speed_rpm, frequency_hz, whirl}`` where the damped
    frequency of tracked mode ``mode`` (0-based column) meets the engine-order line
    f = e Ω / 2π.
    """

    speeds: np.ndarray
    eigenvalues: np.ndarray
    whirl: np.ndarray
    mac: np.ndarray
    engine_orders: list = field(default_factory=lambda: [1.0])
    critical_speeds: list = field(default_factory=list)

    _arrays: ClassVar = ("speeds", "eigenvalues", "whirl", "mac")
    _text_arrays: ClassVar = ("whirl",)

    @property
    def n_modes(self) -> int:
        return self.eigenvalues.shape[1]

    # the modal quantities of EigenvalueMixin, (n_speeds, n_modes), also under plural names
    frequencies = EigenvalueMixin.frequency_hz
    natural_frequencies = EigenvalueMixin.natural_frequency_hz
    damping_ratios = EigenvalueMixin.damping_ratio
    log_decs = EigenvalueMixin.log_dec

    @property
    def speeds_rpm(self) -> np.ndarray:
        return np.asarray(self.speeds) * 30 / np.pi

    def plot(self, ax=None, engine_orders=None, critical=True, **kw):
        """Frequency [Hz] against speed [rpm], each tracked mode coloured by its whirl (forward
        blue, backward red, none grey); engine-order lines dashed; critical speeds as black
        circles (:func:`windmill_fe.viz.plots.campbell`)."""
        campbell = plotting('campbell')
        return campbell(self, ax=ax, engine_orders=engine_orders, critical=critical, **kw)


# ============================================================================ unbalance

def _dof_groups_from_json(v):
    return [[(int(n), str(d)) for n, d in g] for g in v]


@dataclass(eq=False)
class UnbalanceResponse(Result):
    """Steady unbalance response over speed.

    ``Y``, ``Z`` (n_speeds, n_outputs) complex amplitudes [m] of uy and uz of each output:
    uy(t) = Re(Y e^{iωt}), ω = ``ratio`` · Ω the excitation frequency. For a single-DOF output
    ``Y`` holds that DOF and ``Z`` is NaN. ``output_names`` labels the columns and
    ``output_dofs`` lists each output's (node, DOF) pairs.

    Orbit (for lateral pairs): r = uy + i uz = r₊ e^{iωt} + r₋ e^{−iωt} with
    r₊ = (Y + iZ)/2 (forward circle), r₋ = conj((Y − iZ)/2) (backward circle); semi-major axis
    |r₊| + |r₋|, semi-minor ||r₊| − |r₋||, inclination of the major axis from +y
    (arg r₊ + arg r₋)/2 (mod π), whirl forward if |r₊| > |r₋|.
    """

    speeds: np.ndarray
    Y: np.ndarray
    Z: np.ndarray
    output_names: list
    output_dofs: list
    ratio: float = 1.0
    spool: str | None = None

    _arrays: ClassVar = ("speeds", "Y", "Z")
    _decode: ClassVar = {"output_dofs": _dof_groups_from_json}

    def _col(self, name) -> int:
        if isinstance(name, (int, np.integer)):
            return int(name)
        try:
            return self.output_names.index(name)
        except ValueError:
            raise ValueError(f"unknown output {name!r}; this response has "
                             f"{', '.join(map(str, self.output_names))}") from None

    def is_pair(self, name) -> bool:
        return len(self.output_dofs[self._col(name)]) == 2

    @property
    def excitation_frequency(self) -> np.ndarray:
        """ω = ratio · Ω [rad/s] per speed."""
        return self.ratio * np.asarray(self.speeds)

    @property
    def forward(self) -> np.ndarray:
        """r₊ = (Y + iZ)/2, (n_speeds, n_outputs)."""
        return (self.Y + 1j * self.Z) / 2

    @property
    def backward(self) -> np.ndarray:
        """r₋ = conj((Y − iZ)/2), (n_speeds, n_outputs)."""
        return np.conj((self.Y - 1j * self.Z) / 2)

    @property
    def semi_major(self) -> np.ndarray:
        return np.abs(self.forward) + np.abs(self.backward)

    @property
    def semi_minor(self) -> np.ndarray:
        return np.abs(np.abs(self.forward) - np.abs(self.backward))

    @property
    def inclination(self) -> np.ndarray:
        """Angle of the major axis from +y towards +z [rad], in [0, π)."""
        return np.mod((np.angle(self.forward) + np.angle(self.backward)) / 2, np.pi)

    @property
    def whirl(self) -> np.ndarray:
        """"forward" / "backward" / "none" per speed and output."""
        fw, bw = np.abs(self.forward), np.abs(self.backward)
        out = np.where(fw > bw, "forward", np.where(bw > fw, "backward", "none"))
        return np.where(np.isnan(fw + bw), "none", out)

    def complex_amplitude(self, name) -> np.ndarray:
        """Complex amplitudes of one output, shape (n_dofs_of_output, n_speeds): [Y; Z] for a
        lateral pair, [X] for a single DOF."""
        k = self._col(name)
        if self.is_pair(k):
            return np.vstack([self.Y[:, k], self.Z[:, k]])
        return self.Y[:, k][None, :]

    complex = complex_amplitude

    def amplitude(self, name, which: str = "major") -> np.ndarray:
        """Amplitude [m] per speed: for a lateral pair the orbit's semi-major axis ("major",
        the largest radial excursion), "minor", "y" (|Y|) or "z" (|Z|); for a single DOF |X|."""
        k = self._col(name)
        if not self.is_pair(k):
            return np.abs(self.Y[:, k])
        return {"major": self.semi_major[:, k], "minor": self.semi_minor[:, k],
                "y": np.abs(self.Y[:, k]), "z": np.abs(self.Z[:, k])}[which]

    def phase(self, name, which: str = "y") -> np.ndarray:
        """Phase [rad] per speed: arg Y ("y") or arg Z ("z"); for a single DOF arg X."""
        k = self._col(name)
        if not self.is_pair(k) or which == "y":
            return np.angle(self.Y[:, k])
        return np.angle(self.Z[:, k])

    def orbit(self, name, n: int = 73) -> tuple[np.ndarray, np.ndarray]:
        """(uy, uz) [m] of one period of the orbit at every speed, shape (n_speeds, n)."""
        k = self._col(name)
        t = np.linspace(0, 2 * np.pi, n)
        e = np.exp(1j * t)
        return ((self.Y[:, k][:, None] * e).real, (self.Z[:, k][:, None] * e).real)

    def plot(self, ax=None, outputs=None, **kw):
        """Amplitude (log scale; orbit semi-major axis for lateral pairs) and phase of uy
        [deg] against speed [rpm]. ``ax``: two axes (amplitude, phase) or None
        (:func:`windmill_fe.viz.plots.unbalance_response`)."""
        unbalance_response = plotting('unbalance_response')
        return unbalance_response(self, ax=ax, outputs=outputs, **kw)


# ============================================================================ FRF

#: power p of iω per FRF kind: H_kind = (iω)^p H_receptance
FRF_KIND_POWER = {"receptance": 0, "mobility": 1, "accelerance": 2}


@dataclass(eq=False)
class FRF(Result):
    """Frequency response functions H[f, out, in] (complex) at ``frequencies`` [Hz].

    ``kind``: "receptance" (displacement/force), "mobility" (velocity/force = iω H) or
    "accelerance" (acceleration/force = −ω² H); :meth:`to` converts. ``inputs`` / ``outputs``
    label the columns / rows by (node, DOF); ``method`` is "direct" or "modal"; ``speed`` the
    rotor speed [rad/s] at which the FRF holds.
    """

    frequencies: np.ndarray
    H: np.ndarray
    kind: str
    inputs: list
    outputs: list
    method: str = "direct"
    speed: float = 0.0

    _arrays: ClassVar = ("frequencies", "H")
    _decode: ClassVar = {"inputs": dofs_from_json, "outputs": dofs_from_json}

    @property
    def omega(self) -> np.ndarray:
        return 2 * np.pi * np.asarray(self.frequencies, float)

    def to(self, kind: str) -> "FRF":
        """The same FRF as another kind (iω per step receptance → mobility → accelerance). At
        0 Hz, converting down (e.g. mobility → receptance) gives inf/NaN."""
        if kind not in FRF_KIND_POWER:
            raise ValueError(f"unknown FRF kind {kind!r}; expected one of "
                             f"{', '.join(FRF_KIND_POWER)}")
        p = FRF_KIND_POWER[kind] - FRF_KIND_POWER[self.kind]
        with np.errstate(divide="ignore", invalid="ignore"):
            factor = (1j * self.omega) ** p
        H = self.H * factor[:, None, None]
        return FRF(self.frequencies.copy(), H, kind, list(self.inputs), list(self.outputs),
                   self.method, self.speed)

    def receptance(self) -> "FRF":
        return self.to("receptance")

    def mobility(self) -> "FRF":
        return self.to("mobility")

    def accelerance(self) -> "FRF":
        return self.to("accelerance")

    def __call__(self, output, input) -> np.ndarray:
        """H over frequency for one (output, input) pair, given as (node, DOF) or index."""
        def idx(lab, labels, what):
            if isinstance(lab, (int, np.integer)):
                return int(lab)
            lab = (int(lab[0]), str(lab[1]))
            if lab not in labels:
                raise ValueError(f"{what} {lab} not in this FRF ({labels})")
            return labels.index(lab)
        return self.H[:, idx(output, self.outputs, "output"), idx(input, self.inputs, "input")]

    def plot(self, ax=None, db: bool = False, pairs=None, **kw):
        """Magnitude (log scale, or dB re 1 with ``db``) and phase [deg] against frequency
        [Hz] for every (output, input) pair (or ``pairs`` of indices)
        (:func:`windmill_fe.viz.plots.frf`)."""
        frf = plotting('frf')
        return frf(self, ax=ax, db=db, pairs=pairs, **kw)


__all__ = ["Modes", "Campbell", "UnbalanceResponse", "FRF", "FRF_KIND_POWER", "EigenvalueMixin",
           "frequency_hz",
           "natural_frequency_hz", "damping_ratio", "log_dec"]
