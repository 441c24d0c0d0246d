"""Time marching side by side (not a test): the seed's 4-DOF rotor/stator in full annular rub
(models/jeffcott_4dof.yaml, Table 4.1: γ_c = 20, μ = 0.1, h = 2) at Ω = 1.2, 200 revolutions
from the linear steady state, integrated in ONE process by

* ours, compiled      ``integrate(..., compiled=True)``: the numba step loop with the
                      ring_contact kernel (windmill_fe.solvers.marching);
* ours, vectorized    ``integrate(..., compiled=False)``: the NumPy path (today's code before
                      the compiled one; same algorithm, same answers);
* plain SciPy DOP853  ``solve_ivp`` on a hand-written NumPy right-hand side of the same model
                      (what a user writes without the package);
* Exudyn 1.13.6       one NodeGenericODE2 + ObjectGenericODE2 (M, K, D dense), the unbalance and
                      the ring contact force in a Python ``forceUserFunction`` with plain floats
                      (and its analytic ``jacobianUserFunction`` for the implicit solver).

Cases: (1) generalized-α ρ∞ = 0.8 at 64 steps/rev in ours (compiled, vectorized) and Exudyn;
(2) equal accuracy against a tight reference (ours 'rk4' at 4096 steps/rev, its own error
printed as its distance to 2048 steps/rev): Exudyn RK44 128/rev, ours 'rk4' 128/rev, ours DOP853
(compiled right-hand side) and plain SciPy DOP853, both at rtol 1e-5 / atol 1e-7.

Before any timing the final states (q, q̇) and the max rotor radius over the last revolution of
every run are printed against each other (the same model computed by each code). Timings: wall
clock, every code run ``--repeat`` times interleaved (one run of each per round), BLAS threads
pinned to 1 (threadpoolctl) for all; min and median printed, ratios from those measurements
only. The numba start-up is reported apart: the first compiled call of this process (loading
the on-disk cache) and, with ``--cold``, a fresh process with an empty NUMBA_CACHE_DIR (the full
compilation).

    python benchmarks/time_marching.py              # ~1-2 min
    python benchmarks/time_marching.py --repeat 5 --cold
"""
from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp

from windmill_fe import assemble, load_model
from windmill_fe.problem.nonlinear import NonlinearProblem
from windmill_fe.solvers.integration_common import integration_form
from windmill_fe.solvers.time import integrate, linear_initial_state

SPEED = 1.2
N_REV = 200


def problem():
    return NonlinearProblem(assemble(load_model("jeffcott_4dof")), speed=SPEED)


class Model:
    """The plain data of the 4-DOF model for the peer codes (read from our assembled model)."""

    def __init__(self, prob):
        s = prob.system
        self.M, self.C, self.K = (np.asarray(A.toarray()) for A in (s.M, s.C, s.K))
        (u,) = s.unbalances
        self.iy, self.iz, self.me, self.phase = u.iy, u.iz, u.me, u.phase
        (rub,) = prob.elements
        assert rub.law.name == "linear" and rub.law.c == 0 and rub.radius is None
        self.h, self.kc, self.mu = rub.h, rub.law.k, rub.mu
        self.r = [s.index(1, "uy"), s.index(1, "uz")]
        self.s = [s.index(2, "uy"), s.index(2, "uz")]
        q0, v0 = linear_initial_state(integration_form(prob), 0.0)
        self.x0 = np.concatenate([q0, v0])
        self.T = 2 * np.pi * N_REV / SPEED
        self.Minv = np.linalg.inv(self.M)


# ------------------------------------------------------------------ the runs

def run_ours(prob, method, compiled, **kw):
    th = integrate(prob, n_revolutions=N_REV, x0=prob_x0(prob), method=method, progress=False,
                   compiled=compiled, store_velocity=True, **kw)
    return np.concatenate([th.q[:, -1], th.v[:, -1]]), th.amplitude("rotor"), th.nfev


_X0 = {}


def prob_x0(prob):
    if id(prob) not in _X0:
        q0, v0 = linear_initial_state(integration_form(prob), 0.0)
        _X0[id(prob)] = np.concatenate([q0, v0])
    return _X0[id(prob)]


def run_plain_scipy(m: Model, rtol, atol, n_out=64):
    """solve_ivp DOP853 on a NumPy right-hand side written by hand for this model."""
    r, s = np.array(m.r), np.array(m.s)
    iy, iz = m.iy, m.iz
    w2me = m.me * SPEED ** 2

    def rhs(t, y):
        q, v = y[:4], y[4:]
        f = np.zeros(4)
        th = SPEED * t + m.phase
        f[iy] += w2me * np.cos(th)
        f[iz] += w2me * np.sin(th)
        a = q[r] - q[s]
        d = np.hypot(a[0], a[1])
        if d > m.h:
            N = m.kc * (d - m.h)
            n = a / d
            fc = N * n + m.mu * N * np.array([-n[1], n[0]])
            f[r] -= fc
            f[s] += fc
        return np.concatenate([v, m.Minv @ (f - m.C @ v - m.K @ q)])

    t_eval = np.linspace(m.T - 2 * np.pi / SPEED, m.T, n_out + 1)
    sol = solve_ivp(rhs, (0.0, m.T), m.x0, method="DOP853", rtol=rtol, atol=atol,
                    t_eval=t_eval)
    return sol.y[:, -1], float(np.hypot(sol.y[0], sol.y[1]).max()), sol.nfev


def run_exudyn(m: Model, solver: str, steps_per_rev: int, jacobian: bool = True,
               n_out: int = 64):
    """Exudyn: one NodeGenericODE2 + ObjectGenericODE2, Python force (and Jacobian) user
    functions with plain floats; a sensor on the rotor DOFs stored in memory."""
    import exudyn as exu
    from exudyn.itemInterface import NodeGenericODE2, ObjectGenericODE2, SensorNode

    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    node = mbs.AddNode(NodeGenericODE2(referenceCoordinates=[0.0] * 4,
                                       initialCoordinates=list(m.x0[:4]),
                                       initialCoordinates_t=list(m.x0[4:]),
                                       numberOfODE2Coordinates=4))
    ry, rz = m.r
    sy, sz = m.s
    iy, iz, ph, h, kc, mu = m.iy, m.iz, m.phase, m.h, m.kc, m.mu
    w2me = m.me * SPEED * SPEED
    W = SPEED

    def force(mbs, t, item, q, q_t):
        f = [0.0, 0.0, 0.0, 0.0]
        th = W * t + ph
        f[iy] += w2me * math.cos(th)
        f[iz] += w2me * math.sin(th)
        ay, az = q[ry] - q[sy], q[rz] - q[sz]
        d = math.sqrt(ay * ay + az * az)
        if d > h:
            N = kc * (d - h)
            ny, nz = ay / d, az / d
            T = mu * N                      # friction on the stator along t (spin > 0)
            fy, fz = N * ny - T * nz, N * nz + T * ny
            f[ry] -= fy; f[rz] -= fz
            f[sy] += fy; f[sz] += fz
        return f

    def jac(mbs, t, item, q, q_t, fODE2, fODE2_t):
        """−fODE2 ∂f/∂q (the contact force does not depend on q̇ here)."""
        J = [[0.0] * 4 for _ in range(4)]
        ay, az = q[ry] - q[sy], q[rz] - q[sz]
        d = math.sqrt(ay * ay + az * az)
        if d > h:
            N = kc * (d - h)
            ny, nz = ay / d, az / d
            ty, tz = -nz, ny
            Nd = N / d
            # A = ∂(N n + μN t)/∂a = k n⊗n + (N/d) t⊗t + μk t⊗n − μ(N/d) n⊗t
            A = [[kc * ny * ny + Nd * ty * ty + mu * kc * ty * ny - mu * Nd * ny * ty,
                  kc * ny * nz + Nd * ty * tz + mu * kc * ty * nz - mu * Nd * ny * tz],
                 [kc * nz * ny + Nd * tz * ty + mu * kc * tz * ny - mu * Nd * nz * ty,
                  kc * nz * nz + Nd * tz * tz + mu * kc * tz * nz - mu * Nd * nz * tz]]
            rows, cols = (ry, rz), (sy, sz)
            for i in range(2):
                for j in range(2):
                    a = fODE2 * A[i][j]      # −fODE2·∂f/∂q: f_r = −F(a), f_s = +F(a)
                    J[rows[i]][rows[j]] += a
                    J[rows[i]][cols[j]] -= a
                    J[cols[i]][rows[j]] -= a
                    J[cols[i]][cols[j]] += a
        return J

    kw = dict(nodeNumbers=[node], massMatrix=m.M, stiffnessMatrix=m.K, dampingMatrix=m.C,
              forceUserFunction=force)
    if jacobian:
        kw["jacobianUserFunction"] = jac
    mbs.AddObject(ObjectGenericODE2(**kw))
    n_steps = int(steps_per_rev * N_REV)
    sens = mbs.AddSensor(SensorNode(nodeNumber=node, storeInternal=True, writeToFile=False,
                                    outputVariableType=exu.OutputVariableType.Coordinates))
    mbs.Assemble()
    ss = exu.SimulationSettings()
    ss.timeIntegration.numberOfSteps = n_steps
    ss.timeIntegration.endTime = m.T
    ss.timeIntegration.verboseMode = 0
    ss.timeIntegration.generalizedAlpha.spectralRadius = 0.8
    ss.solution.sensors.writePeriod = m.T / (N_REV * n_out)
    ss.solution.file.write = False
    ss.show.computationTime = False
    ss.show.statistics = False
    solver_type = {"rk44": exu.DynamicSolverType.RK44,
                   "genalpha": exu.DynamicSolverType.GeneralizedAlpha}[solver]
    mbs.SolveDynamic(ss, solverType=solver_type)
    x = np.concatenate([mbs.systemData.GetODE2Coordinates(),
                        mbs.systemData.GetODE2Coordinates_t()])
    data = mbs.GetSensorStoredData(sens)
    last = data[:, 0] >= m.T - 2 * np.pi / SPEED - 1e-9
    radius = float(np.hypot(data[last, 1 + ry], data[last, 1 + rz]).max())
    return x, radius, n_steps * (4 if solver == "rk44" else 1)


# ------------------------------------------------------------------ harness

def interleaved(runs: dict, repeat: int) -> dict:
    """{name: [wall times]} with one run of each per round."""
    times = {k: [] for k in runs}
    for _ in range(repeat):
        for name, fn in runs.items():
            t = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t)
    return times


def report(times: dict, base: str, peers: list[str]):
    w = max(len(k) for k in times)
    for k, ts in times.items():
        print(f"  {k:{w}s}  min {min(ts):8.4f} s   median {statistics.median(ts):8.4f} s  "
              f"({len(ts)} runs)")
    for p in peers:
        lo, med = min(times[base]) / min(times[p]), statistics.median(times[base]) / \
            statistics.median(times[p])
        rel = "slower" if lo > 1 else "faster"
        print(f"  {base} / {p}: {lo:.3g}× (min) {med:.3g}× (median)  -> ours "
              f"{max(lo, 1 / lo):.3g}× {rel}")


def cold_start():
    """Seconds of the first compiled call in a fresh process with an empty numba cache."""
    code = ("import time; from windmill_fe import assemble, load_model;"
            "from windmill_fe.problem.nonlinear import NonlinearProblem;"
            "from windmill_fe.solvers.time import integrate;"
            "p = NonlinearProblem(assemble(load_model('jeffcott_4dof')), speed=1.2);"
            "t = time.perf_counter();"
            "integrate(p, n_revolutions=1, method='generalized_alpha', compiled=True,"
            " progress=False);"
            "a = time.perf_counter() - t; t = time.perf_counter();"
            "integrate(p, n_revolutions=1, method='rk4', compiled=True, progress=False);"
            "print(a, time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, NUMBA_CACHE_DIR=d)
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True).stdout.split()
    return float(out[0]), float(out[1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cold", action="store_true",
                    help="also measure the full numba compilation in a fresh process")
    ap.add_argument("--no-exudyn", action="store_true")
    args = ap.parse_args(argv)
    from threadpoolctl import threadpool_limits
    threadpool_limits(limits=1)
    print(f"4-DOF rub (Table 4.1), Ω = {SPEED}, {N_REV} revolutions; load average "
          f"{os.getloadavg()[0]:.2f}")
    if args.cold:
        a, b = cold_start()
        print(f"numba, empty cache (fresh process): first generalized-α call {a:.2f} s, "
              f"then first rk4 call {b:.2f} s (compilation)")
    prob = problem()
    m = Model(prob)
    t = time.perf_counter()
    integrate(prob, n_revolutions=1, method="generalized_alpha", compiled=True, progress=False)
    integrate(prob, n_revolutions=1, method="rk4", compiled=True, progress=False)
    integrate(prob, n_revolutions=1, method="DOP853", compiled=True, progress=False)
    print(f"numba, this process: first compiled calls (cache load) {time.perf_counter() - t:.2f} s"
          " — not counted below")
    have_exudyn = not args.no_exudyn
    if have_exudyn:
        try:
            import exudyn
            print(f"Exudyn {exudyn.__version__}")
        except ImportError:
            have_exudyn = False
            print("Exudyn not installed (pip install -e '.[bench]'): its rows are skipped")

    ga = dict(rho_inf=0.8, steps_per_rev=64)
    runs1 = {"ours compiled gen-α 64/rev": lambda: run_ours(prob, "generalized_alpha", True,
                                                            **ga),
             "ours vectorized gen-α 64/rev": lambda: run_ours(prob, "generalized_alpha", False,
                                                              **ga)}
    if have_exudyn:
        runs1["Exudyn gen-α 64/rev (+jac)"] = lambda: run_exudyn(m, "genalpha", 64, True)
        runs1["Exudyn gen-α 64/rev (no jac)"] = lambda: run_exudyn(m, "genalpha", 64, False)

    ref, _, _ = run_ours(prob, "rk4", True, steps_per_rev=4096)
    ref2, _, _ = run_ours(prob, "rk4", True, steps_per_rev=2048)
    tol = dict(rtol=1e-5, atol=1e-7)
    runs2 = {"ours compiled rk4 128/rev": lambda: run_ours(prob, "rk4", True,
                                                           steps_per_rev=128),
             "ours DOP853 (compiled rhs)": lambda: run_ours(prob, "DOP853", True, **tol),
             "plain SciPy DOP853 (NumPy rhs)": lambda: run_plain_scipy(m, **tol)}
    if have_exudyn:
        runs2["Exudyn RK44 128/rev"] = lambda: run_exudyn(m, "rk44", 128)

    print(f"\nreference: ours rk4 4096/rev; its distance to 2048/rev {np.abs(ref - ref2).max():.1e}")
    print("same model, checked first: final state error |x(T) − x_ref|∞, max rotor radius over "
          "the last revolution, right-hand-side / force evaluations")
    results = {}
    for name, fn in {**runs1, **runs2}.items():
        x, rad, nf = fn()
        results[name] = x
        print(f"  {name:32s} error {np.abs(x - ref).max():.2e}   max radius {rad:.8f}   "
              f"evaluations {nf}")
    x_ga = results["ours compiled gen-α 64/rev"]
    for name in runs1:
        print(f"  final state of {name!r} − ours compiled gen-α: "
              f"{np.abs(results[name] - x_ga).max():.1e}")
    if have_exudyn:
        print(f"  final state of ours rk4 128/rev − Exudyn RK44 128/rev: "
              f"{np.abs(results['ours compiled rk4 128/rev'] - results['Exudyn RK44 128/rev']).max():.1e}")

    print(f"\n(1) generalized-α ρ∞ = 0.8, 64 steps/rev — {args.repeat} interleaved rounds")
    t1 = interleaved(runs1, args.repeat)
    report(t1, "ours compiled gen-α 64/rev", [k for k in t1 if k != "ours compiled gen-α 64/rev"])
    print(f"\n(2) equal accuracy (errors above) — {args.repeat} interleaved rounds")
    t2 = interleaved(runs2, args.repeat)
    report(t2, "ours compiled rk4 128/rev", [k for k in t2 if k != "ours compiled rk4 128/rev"])
    print(f"\nload average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
