"""Forced responses: steady-state unbalance response over speed (:func:`unbalance_response`)
and frequency response functions, direct or modal (:func:`frf`)."""
from __future__ import annotations

import warnings

import numpy as np

from windmill_fe.errors import ConvergenceError
from windmill_fe.linear.arguments import check_dofs, check_positive_int, check_speeds
from windmill_fe.linear.eigensolver import DENSE_MAX_DOFS, DofGeometry, EigenSolver
from windmill_fe.results import FRF, UnbalanceResponse
from windmill_fe.system.linalg import (SingularMatrixError, SpeedMatrices, factor_general,
                                       massless_static_sparse)


_KINDS = ("receptance", "mobility", "accelerance")


def unbalance_response(system, speeds, outputs=None, spool: str | None = None
                       ) -> UnbalanceResponse:
    """Steady-state unbalance response over ``speeds`` [rad/s].

    At every speed Ω solves Z(ω, Ω) X = F(Ω) with Z = K − ω²M + iω(C + ΩG)
    (:meth:`LinearSystem.dynamic_stiffness`), ω = ratio · Ω the excitation frequency of the
    unbalances' spool, and F from :meth:`LinearSystem.unbalance_amplitude` (forward rotating,
    F_y = m e ω² e^{iθ}, F_z = −i F_y). ``spool`` restricts to one spool's unbalances; without
    it all unbalances must share one speed ratio.

    ``outputs``: names of ``system.outputs``, node ids (their uy, uz pair) or (node, dof)
    pairs; default: every named output, else every node with uy and uz.
    """
    speeds = check_speeds(speeds)
    if spool is not None and spool not in system.spool_ratio:
        raise ValueError(f"unknown spool {spool!r}; spools: {', '.join(system.spool_ratio) or 'none'}")
    ubs = [u for u in system.unbalances if spool is None or u.spool == spool]
    if not ubs:
        raise ValueError("the system has no unbalance" + (f" on spool {spool!r}" if spool else ""))
    ratios = sorted({float(u.ratio) for u in ubs})
    if len(ratios) > 1:
        raise ValueError(f"unbalances on spools with different speed ratios {ratios}: pass "
                         f"spool= (one of {', '.join(sorted({u.spool for u in ubs}))})")
    ratio = ratios[0]
    names, groups, idx = _response_outputs(system, outputs)
    ops = SpeedMatrices(system)
    X = np.zeros((len(speeds), len(idx)), complex)
    F = np.stack([system.unbalance_amplitude(float(S), spool) for S in speeds])
    for i, S in enumerate(speeds):
        if not np.any(F[i]):
            continue
        w = ratio * S
        pat, dm, dd, dk = ops.parts(S)
        lu = _factor_dynamic_stiffness(pat, dm, dd, dk, w, f"speed {S:g}",
                                       "the dynamic stiffness is singular (undamped resonance "
                                       "or an unsupported rigid-body motion)",
                                       f"unbalance response at {S:g} rad/s")
        X[i] = lu.solve(F[i])[idx]
    pos = 0
    Y = np.zeros((len(speeds), len(groups)), complex)
    Zc = np.full((len(speeds), len(groups)), np.nan + 1j * np.nan)
    for j, g in enumerate(groups):
        Y[:, j] = X[:, pos]
        if len(g) == 2:
            Zc[:, j] = X[:, pos + 1]
        pos += len(g)
    return UnbalanceResponse(speeds=speeds, Y=Y, Z=Zc, output_names=names, output_dofs=groups,
                             ratio=ratio, spool=spool)


def _response_outputs(system, outputs):
    dofs = system.dofs
    if outputs is None:
        if system.outputs:
            outputs = list(system.outputs)
        else:
            g = DofGeometry.of(system)
            outputs = [int(dofs[i][0]) for i in g.iy]
            if not outputs:
                raise ValueError("the system has no named outputs and no node with uy and uz; "
                                 "pass outputs=")
    elif isinstance(outputs, (str, int, np.integer)) or (
            isinstance(outputs, tuple) and len(outputs) == 2 and isinstance(outputs[1], str)):
        outputs = [outputs]
    names, groups, idx = [], [], []
    for o in outputs:
        if isinstance(o, str):
            if o not in system.outputs:
                raise ValueError(f"unknown output {o!r}; named outputs: "
                                 f"{', '.join(system.outputs) or 'none'}")
            ii = list(system.outputs[o])
            name = o
        elif isinstance(o, (int, np.integer)) and not isinstance(o, bool):
            try:
                ii = [system.dof_map.index(int(o), "uy"), system.dof_map.index(int(o), "uz")]
            except KeyError as exc:
                raise ValueError(f"output node {o}: {exc.args[0]} (a node output needs uy and "
                                 "uz)") from None
            name = f"node {int(o)}"
        elif isinstance(o, (tuple, list)) and len(o) == 2:
            try:
                ii = [system.dof_map.index(int(o[0]), str(o[1]))]
            except KeyError as exc:
                raise ValueError(f"output {tuple(o)}: {exc.args[0]}") from None
            name = f"{int(o[0])}.{o[1]}"
        else:
            raise ValueError(f"output {o!r}: expected an output name, a node id or a "
                             "(node, dof) pair")
        if len(ii) not in (1, 2):
            raise ValueError(f"output {name!r} has {len(ii)} DOFs; expected 1 or a (uy, uz) pair")
        names.append(name)
        groups.append([(int(dofs[i][0]), str(dofs[i][1])) for i in ii])
        idx.extend(ii)
    return names, groups, np.array(idx, dtype=int)


def frf(system, inputs, outputs, frequencies_hz, speed: float = 0.0, kind: str = "receptance",
        method: str = "direct", n_modes: int | None = None, *, sparse: bool | None = None,
        rigid_tol: float = 1e-6) -> FRF:
    """Frequency response functions H[f, out, in] at ``frequencies_hz`` [Hz], rotor speed
    ``speed`` [rad/s].

    ``inputs`` / ``outputs``: (node, dof) pairs, global DOF indices or output names.
    ``kind``: receptance (m/N), mobility (iω H) or accelerance (−ω² H).

    * ``method="direct"``: Z(ω) = K − ω²M + iω(C + ΩG) factorised (sparse LU) per frequency,
      solved for the input columns only.
    * ``method="modal"``: H(ω) = Σ_k x_k y_k^H [0; f] / (iω − λ_k) over λ_k and conj(λ_k)
      (plus real modes), right/left eigenvectors of the first-order pencil biorthonormalised
      (Y^H B X = I, degenerate clusters included), truncated to the lowest ``n_modes`` modes
      (default: all with the dense solver, 20 with the sparse one). DOFs with neither mass nor
      damping add their static compliance (the infinite-eigenvalue part) exactly. Rigid-body
      modes are not included (use the direct method for free-free systems). Vectorised over
      frequencies.
    """
    if kind not in _KINDS:
        raise ValueError(f"unknown FRF kind {kind!r}; expected one of {', '.join(_KINDS)}")
    if method not in ("direct", "modal"):
        raise ValueError(f"unknown FRF method {method!r}; expected 'direct' or 'modal'")
    fr = np.atleast_1d(np.asarray(frequencies_hz, dtype=float))
    if fr.ndim != 1 or fr.size == 0 or not np.all(np.isfinite(fr)):
        raise ValueError("frequencies_hz must be a non-empty 1-D sequence of finite values [Hz]")
    speed = float(check_speeds(speed, "speed")[0])
    ii, in_lab = check_dofs(system, inputs, "input")
    oi, out_lab = check_dofs(system, outputs, "output")
    w = 2 * np.pi * fr
    if method == "direct":
        H = _frf_direct(system, ii, oi, w, speed)
    else:
        if n_modes is not None:
            n_modes = check_positive_int(n_modes, "n_modes")
        H = _frf_modal(system, ii, oi, w, speed, n_modes, sparse, rigid_tol)
    res = FRF(frequencies=fr, H=H, kind="receptance", inputs=in_lab, outputs=out_lab,
              method=method, speed=speed)
    return res if kind == "receptance" else res.to(kind)


def _frf_direct(system, ii, oi, w, speed):
    ops = SpeedMatrices(system)
    pat, dm, dd, dk = ops.parts(speed)
    n = system.n
    E = np.zeros((n, len(ii)), complex)
    E[ii, np.arange(len(ii))] = 1.0
    H = np.empty((len(w), len(oi), len(ii)), complex)
    if n <= 64:  # batched dense solves
        Mm, Dm, Km = (pat.csc(x).toarray() for x in (dm, dd, dk))
        for s0 in range(0, len(w), 256):
            ww = w[s0:s0 + 256][:, None, None]
            Z = Km[None] - ww ** 2 * Mm[None] + 1j * ww * Dm[None]
            try:
                X = np.linalg.solve(Z, np.broadcast_to(E, (len(ww), n, len(ii))))
            except np.linalg.LinAlgError:
                raise ConvergenceError("the dynamic stiffness is singular at some frequency "
                                       "(free-free system at 0 Hz, or an undamped resonance)",
                                       where="FRF (direct)") from None
            H[s0:s0 + 256] = X[:, oi, :]
        return H
    for j, wj in enumerate(w):
        lu = _factor_dynamic_stiffness(pat, dm, dd, dk, wj, f"{wj / 2 / np.pi:g} Hz",
                                       "the dynamic stiffness is singular (free-free system at "
                                       "0 Hz, or an undamped resonance)",
                                       f"FRF (direct) at {wj / 2 / np.pi:g} Hz")
        H[j] = lu.solve(E)[oi]
    return H


def _factor_dynamic_stiffness(pat, dm, dd, dk, w, label, why, where):
    """LU of Z(ω) = K − ω²M + iωD (data on the pattern ``pat``) at ω = ``w`` [rad/s];
    ConvergenceError(``why``, ``where``) if it is singular."""
    try:
        return factor_general(pat, dk - w * w * dm + 1j * w * dd, label)
    except SingularMatrixError:
        raise ConvergenceError(why, where=where) from None


def _frf_modal(system, ii, oi, w, speed, n_modes, sparse, rigid_tol):
    s = EigenSolver(system, sparse=sparse, rigid_tol=rigid_tol, dense_max=DENSE_MAX_DOFS)
    if n_modes is None and s.sparse:
        n_modes = 20
    with s.threads():
        e = s.eig(speed, n_modes or 0, want_left=True)
    lam, Q, n_rigid, real, sel = s.select(e, n_modes, include_overdamped=True)
    U = e.U[:, sel]
    if n_rigid:
        warnings.warn(f"modal FRF: {n_rigid} rigid-body mode(s) are not included; use "
                      "method='direct' for free-free systems", RuntimeWarning, stacklevel=3)
    M, D, K = s.ops.matrices(speed)
    # biorthonormalisation: P_jk = y_j^H B x_k = −u_j^H K q_k / λ_j + λ_k u_j^H M q_k
    Uh = U.conj().T
    P = -(Uh @ (K @ Q)) / lam[:, None] + (Uh @ (M @ Q)) * lam[None, :]
    try:
        Wm = np.linalg.solve(P, Uh[:, ii])  # (m, n_in): P⁻¹ U^H [unit forces]
    except np.linalg.LinAlgError:
        raise ConvergenceError("left and right eigenvectors could not be biorthonormalised "
                               "(defective eigenvalue?)", where=f"modal FRF at {speed:g} rad/s") \
            from None
    Qo = Q[oi]
    s_ = 1j * w[:, None]
    R = 1.0 / (s_ - lam[None, :])
    H = np.einsum("ok,fk,ki->foi", Qo, R, Wm)
    cx = ~real
    if cx.any():
        Rc = 1.0 / (s_ - np.conj(lam[cx])[None, :])
        H += np.einsum("ok,fk,ki->foi", np.conj(Qo[:, cx]), Rc, np.conj(Wm[cx]))
    # static compliance of DOFs with neither mass nor damping (the infinite eigenvalues)
    b0 = massless_static_sparse(M, D)
    if b0.any():
        bi = np.flatnonzero(b0)
        Kbb = K.tocsr()[bi][:, bi].toarray()
        Cbb = np.linalg.inv(Kbb)
        pos = {g: j for j, g in enumerate(bi)}
        for a, o in enumerate(oi):
            for c, i in enumerate(ii):
                if o in pos and i in pos:
                    H[:, a, c] += Cbb[pos[o], pos[i]]
    return H
