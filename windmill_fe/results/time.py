"""Result type of time marching: :class:`TimeHistory` (samples of the chosen outputs, the spool
angle, per-revolution envelopes and the final state). Value type only: imports neither the
solvers nor the viz layer. Times [s], angles [rad], speeds [rad/s].
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from windmill_fe.results.base import Result, _dofs_from_json, plotting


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
    _decode: ClassVar = {"dof_labels": _dofs_from_json,
                         "outputs": lambda d: {k: [int(i) for i in v] for k, v in d.items()}}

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
