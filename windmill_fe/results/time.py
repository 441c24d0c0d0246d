"""Result type of time marching: :class:`TimeHistory` (samples of the chosen outputs, the spool
angle, per-revolution envelopes and the final state). Value type only: imports neither the
solvers nor the viz layer. Times [s], angles [rad], speeds [rad/s].
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from windmill_fe.results.base import Result, dofs_from_json, plotting

__all__ = ["TimeHistory", "revolution_envelopes", "stored_rows"]


def stored_rows(system, nl_index, dofs="all"):
    """Which physical DOFs a time history stores: (rows (global indices, ascending), outputs
    name -> positions in rows, labels [(node, dof)] of rows). ``dofs``: 'all', 'outputs' (the
    model's outputs and the nonlinear DOFs ``nl_index``) or a list of global indices. The
    outputs are the model's (``system.outputs``), else one per node of the nonlinear DOFs
    (``node<id>``: its (uy, uz) pair, or ``node<id>.<dof>`` per single DOF); those not among
    the stored rows are dropped."""
    outputs_global = {k: list(v) for k, v in getattr(system, "outputs", {}).items()}
    if not outputs_global:
        pairs: dict = {}
        all_dofs = system.dofs
        for i in np.asarray(nl_index, np.int64):
            node, d = all_dofs[i]
            pairs.setdefault(node, {})[d] = int(i)
        for node, dd in pairs.items():
            if "uy" in dd and "uz" in dd:
                outputs_global[f"node{node}"] = [dd["uy"], dd["uz"]]
            else:
                for d, i in dd.items():
                    outputs_global[f"node{node}.{d}"] = [i]
    n_phys = len(system.dofs)
    if isinstance(dofs, str):
        if dofs == "all":
            rows = np.arange(n_phys)
        elif dofs == "outputs":
            rows = np.unique(np.concatenate([np.asarray(v, np.int64) for v in
                                             outputs_global.values()]
                                            + [np.asarray(nl_index, np.int64)]))
        else:
            raise ValueError(f"dofs must be 'all', 'outputs' or a list of indices (got {dofs!r})")
    else:
        rows = np.unique(np.asarray(dofs, np.int64))
        if rows.size and (rows[0] < 0 or rows[-1] >= n_phys):
            raise ValueError(f"dofs: indices must lie in 0..{n_phys - 1}")
    outs = {}
    for k, g in outputs_global.items():
        pos = np.searchsorted(rows, g)
        if np.all(pos < rows.size) and np.all(rows[np.minimum(pos, rows.size - 1)] == g):
            outs[k] = [int(p) for p in pos]
    dofs = system.dofs  # a property that builds the whole list: read it once
    labels = [(int(dofs[i][0]), str(dofs[i][1])) for i in rows]
    return rows, outs, labels


def revolution_envelopes(t, phi, outputs: dict, q):
    """Per-revolution envelopes of sampled outputs: (names, mean speed of each complete
    revolution [rad/s] = 2π / its duration, its start time [s], max radial amplitude
    |uy + i uz| (single row: |q|) over it (n_outputs, n_rev)). ``t``, ``phi`` (n_t,) [s], [rad];
    ``outputs`` name -> rows of ``q`` (n_rows, n_t). Revolution boundaries are where φ − φ(t0)
    crosses multiples of 2π (either sense of rotation); a revolution without samples has a NaN
    amplitude. Vectorized over revolutions."""
    names = list(outputs)
    t, phi = np.asarray(t, float), np.asarray(phi, float)
    if t.size < 2:
        return names, np.zeros(0), np.zeros(0), np.zeros((len(names), 0))
    s = 1.0 if phi[-1] >= phi[0] else -1.0
    rev = np.floor(s * (phi - phi[0]) / (2 * np.pi) + 1e-9).astype(np.int64)
    n_full = int(rev[-1])  # revolutions 0..n_full-1 are complete
    if n_full < 1:
        return names, np.zeros(0), np.zeros(0), np.zeros((len(names), 0))
    keep = rev < n_full
    filled = np.zeros(n_full, bool)
    filled[rev[keep]] = True
    bounds = phi[0] + s * 2 * np.pi * np.arange(n_full + 1)
    tb = np.interp(s * bounds, s * phi, t)
    speed = s * 2 * np.pi / np.diff(tb)
    amp = np.zeros((len(names), n_full))
    for j, nme in enumerate(names):
        r = outputs[nme]
        x = np.hypot(q[r[0]], q[r[1]]) if len(r) == 2 else np.abs(q[r[0]])
        if filled.all():
            amp[j] = np.maximum.reduceat(x[keep], np.searchsorted(rev[keep], np.arange(n_full)))
        else:
            a = np.full(n_full, -np.inf)
            np.maximum.at(a, rev[keep], x[keep])
            amp[j] = np.where(filled, a, np.nan)
    return names, speed, tb[:-1], amp


@dataclass(eq=False)
class TimeHistory(Result):
    """A time history.

    ``t`` (n_t,) [s]; ``q`` (n_rows, n_t) physical displacements of the DOFs ``dof_index``
    (global indices; ``dof_labels`` their (node, DOF)); ``v`` the velocities (same shape) or
    None; ``phi``, ``omega`` (n_t,) reference angle [rad] and speed [rad/s]; ``outputs`` maps
    names to rows of ``q`` (a pair = a radial (uy, uz) output); per-revolution envelopes
    ``env_amplitude`` (n_outputs, n_rev) for ``env_names`` against ``env_speed`` (n_rev,) (mean
    speed of each revolution) and ``env_time`` (n_rev,) (its start); solver statistics
    ``nfev`` (right-hand side / force evaluations), ``njev`` (Jacobian evaluations), ``nlu``
    (factorisations), ``n_steps``; ``success`` and ``message``; ``reduction`` describes the
    coordinates integrated ('physical', 'modal (8 modes)', ...).
    """

    t: np.ndarray
    q: np.ndarray
    phi: np.ndarray
    omega: np.ndarray
    dof_index: np.ndarray
    dof_labels: list
    outputs: dict
    env_names: list
    env_speed: np.ndarray
    env_time: np.ndarray
    env_amplitude: np.ndarray
    v: np.ndarray | None = None
    method: str = ""
    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    n_steps: int = 0
    success: bool = True
    message: str = ""
    reduction: str = "physical"
    rtol: float = float("nan")
    atol: float = float("nan")
    step: float = float("nan")
    wall_time: float = float("nan")

    _arrays: ClassVar = ("t", "q", "phi", "omega", "dof_index", "env_speed", "env_time",
                         "env_amplitude", "v")
    _decode: ClassVar = {"dof_labels": dofs_from_json,
                         "outputs": lambda d: {k: [int(i) for i in v] for k, v in d.items()}}

    @classmethod
    def from_samples(cls, t, q, phi, omega, *, dof_index, dof_labels, outputs: dict, v=None,
                     method: str = "", stats: dict | None = None, success: bool = True,
                     message: str = "", reduction: str = "physical", rtol: float = float("nan"),
                     atol: float = float("nan"), step: float = float("nan"),
                     wall_time: float = float("nan"), envelopes=None) -> "TimeHistory":
        """A TimeHistory from sampled physical states — what every integrator (native or a
        backend such as Exudyn) hands back. ``t`` (n_t,) increasing [s]; ``q`` (and ``v``)
        (n_rows, n_t) displacements (velocities) of the DOFs ``dof_index`` with labels
        ``dof_labels`` [(node, dof)]; ``phi``, ``omega`` (n_t,) reference angle [rad] and
        speed [rad/s]; ``outputs`` name -> rows of ``q``; ``stats`` the solver statistics
        (keys nfev, njev, nlu, n_steps; missing ones 0); ``envelopes`` (names, speed, time,
        amplitude) as :func:`revolution_envelopes` returns, computed from the samples when None.
        Shapes are checked (ValueError naming the offending argument); non-finite samples are
        refused (a diverged march is a failure, never a result)."""
        t = np.asarray(t, float)
        q = np.atleast_2d(np.asarray(q, float))
        phi, omega = np.asarray(phi, float), np.asarray(omega, float)
        dof_index = np.asarray(dof_index, np.int64)
        if t.ndim != 1 or (t.size > 1 and np.any(np.diff(t) <= 0)):
            raise ValueError("t must be a one-dimensional increasing array of sample times")
        if q.shape != (dof_index.size, t.size):
            raise ValueError(f"q must be (len(dof_index), len(t)) = ({dof_index.size}, "
                             f"{t.size}); got {q.shape}")
        if v is not None:
            v = np.atleast_2d(np.asarray(v, float))
            if v.shape != q.shape:
                raise ValueError(f"v must have the shape of q {q.shape}; got {v.shape}")
        for name, a in (("phi", phi), ("omega", omega)):
            if a.shape != t.shape:
                raise ValueError(f"{name} must be (len(t),) = ({t.size},); got {a.shape}")
        if len(dof_labels) != dof_index.size:
            raise ValueError(f"dof_labels must have {dof_index.size} entries; got "
                             f"{len(dof_labels)}")
        outputs = {str(k): [int(i) for i in r] for k, r in outputs.items()}
        for k, r in outputs.items():
            if not r or len(r) > 2 or min(r) < 0 or max(r) >= dof_index.size:
                raise ValueError(f"output {k!r}: rows {r} must be 1 or 2 rows of q "
                                 f"(0..{dof_index.size - 1})")
        if not (np.isfinite(q).all() and (v is None or np.isfinite(v).all())):
            raise ValueError("non-finite samples (a diverged march): not a time history")
        names, es, et, ea = revolution_envelopes(t, phi, outputs, q) if envelopes is None \
            else envelopes
        st = {"nfev": 0, "njev": 0, "nlu": 0, "n_steps": 0, **(stats or {})}
        return cls(t=t, q=q, phi=phi, omega=omega, dof_index=dof_index,
                   dof_labels=[(int(a), str(b)) for a, b in dof_labels], outputs=outputs,
                   env_names=list(names), env_speed=np.asarray(es, float),
                   env_time=np.asarray(et, float), env_amplitude=np.asarray(ea, float), v=v,
                   method=str(method), nfev=int(st["nfev"]), njev=int(st["njev"]),
                   nlu=int(st["nlu"]), n_steps=int(st["n_steps"]), success=bool(success),
                   message=str(message), reduction=str(reduction), rtol=float(rtol),
                   atol=float(atol), step=float(step), wall_time=float(wall_time))

    # ------------------------------------------------------------------ access
    def rows(self, name: str) -> list:
        if name not in self.outputs:
            raise KeyError(f"no output {name!r}; have {', '.join(self.outputs)}")
        return list(self.outputs[name])

    def dof(self, node: int, dof: str) -> np.ndarray:
        """q of one physical DOF over time."""
        lab = (int(node), str(dof))
        if lab not in self.dof_labels:
            raise KeyError(f"DOF {lab} was not stored (pass dofs='all' or include it)")
        return self.q[self.dof_labels.index(lab)]

    def radial(self, name: str) -> np.ndarray:
        """|uy + i uz| over time of a radial output (single DOF: |q|)."""
        r = self.rows(name)
        if len(r) == 2:
            return np.hypot(self.q[r[0]], self.q[r[1]])
        return np.abs(self.q[r[0]])

    def complex(self, name: str) -> np.ndarray:
        """uy + i uz over time of a radial output."""
        r = self.rows(name)
        if len(r) != 2:
            raise ValueError(f"output {name!r} is not a radial (uy, uz) pair")
        return self.q[r[0]] + 1j * self.q[r[1]]

    def envelope(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(mean speed of each revolution [rad/s], max radial amplitude in it)."""
        if name not in self.env_names:
            raise KeyError(f"no envelope {name!r}; have {', '.join(self.env_names)}")
        return self.env_speed, self.env_amplitude[self.env_names.index(name)]

    def amplitude(self, name: str, last_revolutions: int = 1) -> float:
        """Largest radial amplitude over the last ``last_revolutions`` complete revolutions."""
        _, a = self.envelope(name)
        if not a.size:
            return float(np.max(self.radial(name)))
        return float(np.max(a[-int(last_revolutions):]))

    def jump_speeds(self, name: str, ratio: float = 1.5, smooth: int = 3,
                    elasticity: float = 20.0) -> np.ndarray:
        """Speeds at which the envelope jumps. With A̅⁻ and A̅⁺ the mean envelope over the
        ``smooth`` revolutions before and after a revolution boundary and Ω⁻, Ω⁺ their mean
        speeds, a jump is where |ln(A̅⁺/A̅⁻)| > ln(``ratio``) *and* the elasticity
        |ln(A̅⁺/A̅⁻) / ln(Ω⁺/Ω⁻)| > ``elasticity`` — an abrupt change, not the smooth growth
        of an unbalance response (elasticity 2, from m e Ω²) or the flank of a linear
        resonance (≈ 1/(2ζ) = 10 for ζ = 0.05). Returns one speed per jump (the boundary of
        steepest change). The elasticity of a jump scales as 1/Ω̇: lower ``elasticity`` for
        fast sweeps.

        A sweep through a fold of the periodic branch jumps *after* it (run-up past an upper
        fold, run-down past a lower one) by the slow-passage delay of a saddle-node,
        ΔΩ ≈ 2.338 (κ²/4)^{-1/3} Ω̇^{2/3} to leading order, κ from the critical exponent
        λ = −κ √|Ω_f − Ω| on the stable branch: on the seed's case A at Table 4.1's
        Ω̇ = 0.001, +3.6 % of the fold speed, +1.6 % at Ω̇/4 (benchmarks/README.md,
        tests/test_solver_speedups.py)."""
        s, a = self.envelope(name)
        k = int(smooth)
        if a.size < 2 * k + 2:
            return np.zeros(0)

        def window_means(x):
            c = np.concatenate([[0.0], np.cumsum(x)])
            return (c[k:-k] - c[:-2 * k]) / k, (c[2 * k:] - c[k:-k]) / k

        before, after = window_means(a)
        sb, sa = window_means(s)
        lr = np.abs(np.log(np.maximum(after, 1e-300) / np.maximum(before, 1e-300)))
        with np.errstate(divide="ignore", invalid="ignore"):
            el = lr / np.abs(np.log(np.abs(sa) / np.abs(sb)))
        hit = (lr > np.log(ratio)) & (el > elasticity)
        out = []
        i = 0
        while i < hit.size:
            if hit[i]:
                j = i
                while j + 1 < hit.size and hit[j + 1]:
                    j += 1
                m = i + int(np.argmax(lr[i:j + 1]))
                out.append(0.5 * (s[m + k - 1] + s[m + k]))
                i = j + 1
            else:
                i += 1
        return np.asarray(out)

    # ------------------------------------------------------------------ plots
    def plot(self, ax=None, kind: str = "auto", outputs=None, **kw):
        """``kind``: 'envelope' (max radial amplitude per revolution vs speed, for sweeps;
        the default when the speed varies), 'time' (radial amplitude over time), 'orbit'
        (uy vs uz over the last revolutions with the 1/rev strobe; the default at constant
        speed), 'spectrum' (full spectrum), 'waterfall' (Z-mod of a sweep), 'depth' (contact
        penetration; pass ``problem=``) — :func:`windmill_fe.viz.plots.plot`."""
        plot = plotting('plot')
        return plot(self, kind, output=outputs, ax=ax, **kw)
