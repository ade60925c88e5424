#!/usr/bin/env python
"""Benchmark of the normal-contact solver ``sim_core.contact`` against its open-source peers (issue 3).

Runs in one process, single-threaded (thread counts pinned before numpy is imported):

1. Hertz, S1002 tread on the 60E1 R300 crown (R_x = 0.46 m, R_y = 0.30 m, Q = 98.1 kN, steel), n × n cells
   over ±1.5a × ±1.5b, force-controlled, converged to 1e-6 p_max, n = 64 and 128:
   * "cold": from nothing; "warm": from the converged solution of the previous load step (Q × 0.99);
   * every solver's pressure error against a tightly converged reference of the same discrete problem is
     printed (ContactMechanics uses the same Love influence coefficients; tamaas' "dcfft" operator uses its
     own, so its error is also given against its own tightly converged solution);
   * the peers' tolerances are calibrated (untimed) to the loosest value that reaches 1e-6 p_max.
2. A wheel–crossing-like sequence (moving, changing, one- and two-patch gaps) — cost per time step with a
   warm start from the previous step, on a fixed wheel-following grid.
3. Small windows: the dense reference against the fft path (the automatic method choice).

Peers (optional ``bench`` extra): ``pip install contactmechanics tamaas``; each is skipped when absent.
Usage: ``python scripts/bench_contact.py [--quick]``. Prints medians and ratios (peer time / ours).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS",
             "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim_core.contact import STEEL_ON_STEEL, hertz_elliptic, influence_operator, solve_normal  # noqa: E402

ESTAR = STEEL_ON_STEEL.combined_modulus
TARGET = 1e-6  # accuracy, relative to p_max


def median_ms(times):
    return 1e3 * float(np.median(times))


def rel_err(p, ref):
    return float(np.max(np.abs(p - ref)) / np.max(ref))


# ----------------------------------------------------------------------------------------------------------
# Peers (each wrapper works on our (ny, nx) layout; gap = undeformed separation, force in N)
# ----------------------------------------------------------------------------------------------------------


class OursSolver:
    name = "sim_core.contact"

    def __init__(self, gap, dx, dy, **kw):
        self.dx, self.dy, self.kw = dx, dy, kw
        self.set_gap(gap)

    def set_gap(self, gap):
        self.gap = gap

    def solve(self, force, warm=None):
        r = solve_normal(self.gap, self.dx, self.dy, force=force, tol=TARGET, warm_start=warm, **self.kw)
        return r.pressure, r, r.iterations


class CMSolver:
    """ContactMechanics: FreeFFTElasticHalfSpace + NonSmoothContactSystem (Polonsky–Keer CG)."""

    name = "ContactMechanics"

    def __init__(self, gap, dx, dy, pentol_rel=1e-6):
        from ContactMechanics import FreeFFTElasticHalfSpace

        ny, nx = gap.shape
        self.dx, self.dy, self.shape = dx, dy, (ny, nx)
        self.sub = FreeFFTElasticHalfSpace((nx, ny), ESTAR, (nx * dx, ny * dy))
        self.a00 = influence_operator(ny, nx, dx, dy).diagonal
        self.pentol_rel = pentol_rel
        self.set_gap(gap)

    def set_gap(self, gap):
        from ContactMechanics.Systems import NonSmoothContactSystem
        from SurfaceTopography import Topography

        ny, nx = self.shape
        topo = Topography(-gap.T.copy(), physical_sizes=(nx * self.dx, ny * self.dy))
        self.system = NonSmoothContactSystem(self.sub, topo)

    def solve(self, force, warm=None, pscale=None):
        pscale = pscale if pscale is not None else self._pscale
        kw = dict(external_force=force, pentol=self.pentol_rel * self.a00 * pscale,
                  forcetol=self.pentol_rel * pscale * self.dx * self.dy, maxiter=100000)
        if warm is not None:
            f0 = np.zeros(self.sub.nb_subdomain_grid_pts)
            ny, nx = self.shape
            f0[:nx, :ny] = -warm.T * (self.dx * self.dy)
            kw["initial_forces"] = f0
        sol = self.system.minimize_proxy(**kw)
        if not sol.success:
            raise RuntimeError(f"ContactMechanics did not converge: {sol.message}")
        return sol.jac.T / (self.dx * self.dy), sol, int(sol.nit)

    _pscale = 1e9


class TamaasSolver:
    """tamaas PolonskyKeerRey with the non-periodic 'dcfft' operator (registered on the model *and* set on the
    solver — without setIntegralOperator tamaas silently solves the periodic problem)."""

    name = "tamaas (dcfft)"

    def __init__(self, gap, dx, dy, tolerance=1e-6):
        import tamaas as tm

        tm.set_log_level(tm.LogLevel.error)
        self.tm = tm
        ny, nx = gap.shape
        self.dx, self.dy, self.shape = dx, dy, (ny, nx)
        self.model = tm.ModelFactory.createModel(tm.model_type.basic_2d, [nx * dx, ny * dy], [nx, ny])
        self.model.E = ESTAR  # with ν = 0 the contact modulus E/(1 − ν²) is E*
        self.model.nu = 0.0
        tm.ModelFactory.registerNonPeriodic(self.model, "dcfft")
        self.tolerance = tolerance
        self.set_gap(gap)

    def set_gap(self, gap):
        self.surface = np.ascontiguousarray(-gap.T)
        self.solver = self.tm.PolonskyKeerRey(self.model, self.surface, self.tolerance)
        self.solver.setIntegralOperator("dcfft")
        self.solver.max_iter = 100000

    def solve(self, force, warm=None):
        ny, nx = self.shape
        tr = self.model.traction
        if warm is None:
            tr[...] = 0.0
        else:
            tr[...] = warm.T.reshape(tr.shape)
        self.solver.solve(force / (nx * self.dx * ny * self.dy))
        p = np.array(self.model.traction).reshape(nx, ny).T
        return p, None, -1


def available(mod):
    try:
        __import__(mod)
        return True
    except Exception:  # noqa: BLE001 - any import failure means "not available"
        return False


# ----------------------------------------------------------------------------------------------------------
# 1. Hertz
# ----------------------------------------------------------------------------------------------------------


def hertz_case(n):
    hz = hertz_elliptic(0.46, 0.30, 98.1e3)
    dx, dy = 3 * hz.a / n, 3 * hz.b / n
    x = (np.arange(n) - (n - 1) / 2) * dx
    y = (np.arange(n) - (n - 1) / 2) * dy
    gap = x[None, :] ** 2 / (2 * 0.46) + y[:, None] ** 2 / (2 * 0.30)
    return hz, gap, dx, dy


def bench_hertz(n, repeats, have_cm, have_tm):
    hz, gap, dx, dy = hertz_case(n)
    F = 98.1e3
    ref = solve_normal(gap, dx, dy, force=F, tol=1e-10, single_precision_directions=False, potential_area="full")
    prev = solve_normal(gap, dx, dy, force=0.99 * F, tol=1e-10, single_precision_directions=False,
                        potential_area="full")
    entries = []  # (solver, warm-start pressure, reference pressure, note)
    ours = OursSolver(gap, dx, dy)
    ours.solve(F)  # build (memoise) the FFT operators, compile numba: not part of a solve
    entries.append((ours, prev, ref.pressure, "tol=1e-6"))
    if have_cm:
        # Calibrate pentol (untimed): the loosest that reaches the target error.
        for rel in (1e-6, 5e-7, 2e-7, 1e-7, 3e-8):
            cm = CMSolver(gap, dx, dy, pentol_rel=rel)
            cm._pscale = hz.p0
            p, _, _ = cm.solve(F)
            if rel_err(p, ref.pressure) <= TARGET:
                break
        entries.append((cm, prev.pressure, ref.pressure, f"pentol={cm.pentol_rel:g}·A00·p0"))
    if have_tm:
        tight = TamaasSolver(gap, dx, dy, tolerance=1e-10)
        p_tm_ref, _, _ = tight.solve(F)
        p_tm_prev, _, _ = TamaasSolver(gap, dx, dy, tolerance=1e-10).solve(0.99 * F)
        for tol in (1e-6, 3e-7, 1e-7, 3e-8, 1e-8, 1e-9):
            tm_s = TamaasSolver(gap, dx, dy, tolerance=tol)
            p, _, _ = tm_s.solve(F)
            if rel_err(p, p_tm_ref) <= TARGET:
                break
        entries.append((tm_s, p_tm_prev, p_tm_ref,
                        f"tolerance={tm_s.tolerance:g}; errors vs its own tight solve, which is "
                        f"{rel_err(p_tm_ref, ref.pressure):.0e} from the reference"))
    # Interleave the solvers in every repeat, so that a change of machine load affects them alike.
    times = {id(e[0]): ([], []) for e in entries}
    last = {}
    for _ in range(repeats):
        for solver, warm_p, _, _ in entries:
            t0 = time.perf_counter()
            pc, _, it_c = solver.solve(F)
            t1 = time.perf_counter()
            pw, _, it_w = solver.solve(F, warm=warm_p)
            t2 = time.perf_counter()
            times[id(solver)][0].append(t1 - t0)
            times[id(solver)][1].append(t2 - t1)
            last[id(solver)] = (pc, pw, it_c, it_w)
    rows = []
    for solver, _, pref, note in entries:
        cold, warm = times[id(solver)]
        pc, pw, it_c, it_w = last[id(solver)]
        its = f"{it_c}/{it_w}" if it_c is not None and it_c >= 0 else "-"
        rows.append(dict(name=solver.name, cold=median_ms(cold), warm=median_ms(warm), err_c=rel_err(pc, pref),
                         err_w=rel_err(pw, pref), it=its, note=note))
    return hz, ref, rows


def print_hertz(n, hz, ref, rows):
    print(f"\n## Hertz {n}x{n} cells over ±1.5a × ±1.5b ({int(ref.contact.sum())} in contact), force-controlled, "
          f"to {TARGET:g} p_max")
    print(f"   reference: p_max = {ref.max_pressure / 1e6:.2f} MPa (Hertz {hz.p0 / 1e6:.2f}), approach = "
          f"{ref.approach * 1e3:.5f} mm (Hertz {hz.approach * 1e3:.5f})")
    ours = rows[0]
    print(f"   {'solver':<20} {'cold ms':>9} {'warm ms':>9} {'cold/ours':>9} {'warm/ours':>9} {'err cold':>9} "
          f"{'err warm':>9}  iters(c/w)  note")
    for r in rows:
        print(f"   {r['name']:<20} {r['cold']:9.2f} {r['warm']:9.2f} {r['cold'] / ours['cold']:9.1f} "
              f"{r['warm'] / ours['warm']:9.1f} {r['err_c']:9.1e} {r['err_w']:9.1e}  {r['it']:>10}  {r['note']}")


# ----------------------------------------------------------------------------------------------------------
# 2. Wheel–crossing-like sequence
# ----------------------------------------------------------------------------------------------------------


def crossing_sequence(n_steps):
    """Gaps and forces of a synthetic wing-rail → nose transfer on a wheel-following grid.

    Grid: x ∈ [−14, 14] mm (dx = 0.5 mm), y ∈ [−10, 28] mm (dy = 0.25 mm), 57 × 153 cells. Two bodies, both
    with the wheel's rolling radius R_x = 0.46 m: the wing rail (lateral relative radius 0.25 m, conformal,
    laterally elongated patch), moving 3 mm to the field side, falling away by 0.4 mm; the nose (lateral
    radius 20 mm, thin high-pressure patch), at y = 22 → 20 mm, rising by 0.4 mm. Their heights cross half-way:
    two-point contact for roughly the middle quarter of the steps. Force: the static 98.1 kN with a
    sleeper-passing ripple, a dip at the two-point contact and an impact peak just after it.
    """
    dx, dy = 0.5e-3, 0.25e-3
    x = np.arange(-28, 29) * dx
    y = np.arange(-40, 113) * dy
    X, Y = np.meshgrid(x, y)
    steps = []
    for k in range(n_steps):
        s = k / (n_steps - 1)
        yw, yn = 3e-3 * s, 22e-3 - 2e-3 * s
        zw, zn = 0.4e-3 * s, 0.4e-3 * (1 - s)
        gw = X**2 / (2 * 0.46) + (Y - yw) ** 2 / (2 * 0.25) + zw
        gn = X**2 / (2 * 0.46) + (Y - yn) ** 2 / (2 * 0.02) + zn
        gap = np.minimum(gw, gn)
        F = 98.1e3 * (1 + 0.08 * np.sin(2 * np.pi * 6 * s) - 0.35 * np.exp(-((s - 0.5) / 0.04) ** 2)
                      + 0.9 * np.exp(-((s - 0.58) / 0.03) ** 2))
        steps.append((gap, float(F)))
    return steps, dx, dy, (x[0], y[0])


def bench_sequence(n_steps, have_cm, have_tm, peer_steps):
    steps, dx, dy, origin = crossing_sequence(n_steps)
    ny, nx = steps[0][0].shape
    out = {}

    # Ours, automatic potential area, warm start from the previous step.
    solve_normal(steps[0][0], dx, dy, force=steps[0][1])  # compile / memoise

    def ours_auto(gap, F, prev):
        r = solve_normal(gap, dx, dy, force=F, warm_start=prev, origin=origin)
        return r, r

    def ours_full(gap, F, prev):
        r = solve_normal(gap, dx, dy, force=F, warm_start=prev, origin=origin, potential_area="full")
        return r, r

    def ours_cold(gap, F, prev):
        r = solve_normal(gap, dx, dy, force=F, origin=origin)
        return r, r

    runs = [("ours: auto area, warm", ours_auto), ("ours: full grid, warm", ours_full),
            ("ours: auto area, cold", ours_cold)]
    if have_cm:
        cm = CMSolver(steps[0][0], dx, dy, pentol_rel=1e-6)

        def cm_step(gap, F, prev):
            cm.set_gap(gap)
            cm._pscale = 1e9
            p, _, it = cm.solve(F, warm=prev)
            return p, it

        cm_step(*steps[0], None)
        runs.append(("ContactMechanics: full grid, warm", cm_step))
    if have_tm:
        tms = TamaasSolver(steps[0][0], dx, dy, tolerance=1e-6)

        def tm_step(gap, F, prev):
            tms.set_gap(gap)
            p, _, _ = tms.solve(F, warm=prev)
            return p, None

        runs.append(("tamaas: full grid, warm", tm_step))
    # Interleave the runs step by step (each keeps its own warm-start chain).
    state = {label: None for label, _ in runs}
    for label, _ in runs:
        out[label] = ([], [])
    for k, (gap, F) in enumerate(steps):
        for label, fn in runs:
            if k >= peer_steps and not label.startswith("ours"):
                continue
            t0 = time.perf_counter()
            state[label], info = fn(gap, F, state[label])
            out[label][0].append(time.perf_counter() - t0)
            out[label][1].append(info)
    out = {label: (np.array(t), extra) for label, (t, extra) in out.items()}
    results = out["ours: auto area, warm"][1]
    # Accuracy check on a sample of steps: cold, tight, full-grid solves.
    errs = []
    for k in range(0, n_steps, max(1, n_steps // 12)):
        gap, F = steps[k]
        tight = solve_normal(gap, dx, dy, force=F, tol=1e-10, potential_area="full")
        errs.append(rel_err(results[k].pressure, tight.pressure))
    n2 = sum(1 for r in results if r.n_patches >= 2)
    wins = [r.window for r in results]
    sizes = [(w[0].stop - w[0].start) * (w[1].stop - w[1].start) for w in wins]
    print(f"\n## Wheel–crossing-like sequence: {n_steps} steps, grid {ny}x{nx} cells (dx = {dx * 1e3:g} mm, dy = "
          f"{dy * 1e3:g} mm), force-controlled, {TARGET:g} p_max")
    forces = [F for _, F in steps]
    pmax = [r.max_pressure / 1e6 for r in results]
    print(f"   two-patch steps: {n2}; force {min(forces) / 1e3:.1f}–{max(forces) / 1e3:.1f} kN; "
          f"p_max {min(pmax):.0f}–{max(pmax):.0f} MPa; "
          f"auto window {min(sizes)}–{max(sizes)} cells (median {int(np.median(sizes))})")
    print(f"   max error of the warm auto-area solves against tight full-grid solves (every "
          f"{max(1, n_steps // 12)}th step): {max(errs):.1e} p_max")
    base = np.median(out["ours: auto area, warm"][0])
    print(f"   {'run':<36} {'steps':>5} {'median ms':>9} {'mean ms':>8} {'max ms':>8} {'ratio':>6}")
    for label, (t, _) in out.items():
        print(f"   {label:<36} {t.size:5d} {1e3 * np.median(t):9.2f} {1e3 * t.mean():8.2f} {1e3 * t.max():8.2f} "
              f"{np.median(t) / base:6.1f}")
    its = [r.iterations for r in results]
    meths = {m: sum(1 for r in results if r.method == m) for m in {r.method for r in results}}
    print(f"   ours (auto, warm): iterations median {int(np.median(its))}, max {max(its)}; methods {meths}")
    return out


def bench_small_windows(repeats):
    """Dense Kalker active set vs the fft path on small Hertz windows (sets ``DENSE_AUTO_MAX_CELLS``)."""
    print("\n## Small windows: dense reference vs fft (Hertz as above, n × n cells, to 1e-6 p_max)")
    print(f"   {'n':>3} {'cells':>5} {'dense cold':>10} {'dense warm':>10} {'fft cold':>9} {'fft warm':>9}  (ms)")
    for n in (8, 12, 16, 20, 24, 32):
        hz, gap, dx, dy = hertz_case(n)
        row = []
        for meth in ("dense", "fft"):
            prev = solve_normal(gap, dx, dy, force=0.99 * 98.1e3, method=meth, potential_area="full")
            tc, tw = [], []
            for _ in range(repeats):
                t0 = time.perf_counter()
                solve_normal(gap, dx, dy, force=98.1e3, method=meth, potential_area="full")
                t1 = time.perf_counter()
                solve_normal(gap, dx, dy, force=98.1e3, method=meth, potential_area="full", warm_start=prev)
                t2 = time.perf_counter()
                tc.append(t1 - t0)
                tw.append(t2 - t1)
            row += [median_ms(tc), median_ms(tw)]
        print(f"   {n:3d} {n * n:5d} {row[0]:10.2f} {row[1]:10.2f} {row[2]:9.2f} {row[3]:9.2f}")


def _two_patch_gap(n, d):
    """A wing-rail-like ellipse and a thin nose-like ellipse far apart (the crossing's two-point contact)."""
    x = (np.arange(n) - n / 2 + 0.5) * d
    X, Y = np.meshgrid(x, x)
    wing = X**2 / (2 * 0.46) + (Y + 0.25 * n * d) ** 2 / (2 * 0.3)
    nose = X**2 / (2 * 0.46) + (Y - 0.3 * n * d) ** 2 / (2 * 0.01) + 2e-6
    return np.minimum(wing, nose)


def bench_subset(repeats):
    """Approach control: the "subset" method (cells with gap < δ only) vs the windowed fft path
    (sets ``SUBSET_AUTO_MAX_CELLS``)."""
    print("\n## Approach control: subset vs windowed fft (to 1e-4 p_max, as in the time loop; ms)")
    print(f"   {'case':>22} {'window':>7} {'candidates':>10} {'subset':>8} {'fft':>8}")
    cases = []
    for n in (16, 24, 32, 40):  # Hertz sphere R = 0.3 m filling a ±1.5 a window
        a, d = 4e-3, 3 * 4e-3 / n
        x = (np.arange(n) - n / 2 + 0.5) * d
        X, Y = np.meshgrid(x, x)
        cases.append((f"Hertz {n}x{n}", (X**2 + Y**2) / (2 * 0.3), d, a * a / 0.3))
    for n in (40, 50):
        g = _two_patch_gap(n, 1e-3)
        cases.append((f"two patches {n}x{n}", g, 1e-3, float(g.min()) + 40e-6))
    for name, gap, d, delta in cases:
        row = []
        for meth in ("subset", "fft"):
            solve_normal(gap, d, d, approach=delta, method=meth, tol=1e-4)
            ts = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                solve_normal(gap, d, d, approach=delta, method=meth, tol=1e-4)
                ts.append(time.perf_counter() - t0)
            row.append(median_ms(ts))
        print(f"   {name:>22} {gap.size:7d} {int(np.count_nonzero(gap < delta)):10d} {row[0]:8.2f} {row[1]:8.2f}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats and steps (smoke run)")
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    have_cm = available("ContactMechanics")
    have_tm = available("tamaas")
    import scipy

    print("# sim_core.contact benchmark")
    print(f"   machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs visible, one thread used; "
          f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}")
    try:
        with open("/proc/cpuinfo") as fh:
            model = next((line.split(":", 1)[1].strip() for line in fh if line.startswith("model name")), "")
        print(f"   cpu: {model}")
    except OSError:
        pass
    vers = []
    if have_cm:
        import ContactMechanics

        vers.append(f"ContactMechanics {getattr(ContactMechanics, '__version__', '?')}")
    else:
        vers.append("ContactMechanics: not installed (skipped)")
    if have_tm:
        import tamaas

        vers.append(f"tamaas {tamaas.__version__}")
    else:
        vers.append("tamaas: not installed (skipped)")
    print("   peers: " + ", ".join(vers))
    summary = {}
    for n, reps in ((64, 5 if args.quick else 25), (128, 3 if args.quick else 9)):
        hz, ref, rows = bench_hertz(n, reps, have_cm, have_tm)
        print_hertz(n, hz, ref, rows)
        summary[n] = rows
    n_steps = 60 if args.quick else 240
    bench_sequence(n_steps, have_cm, have_tm, peer_steps=n_steps)
    bench_small_windows(5 if args.quick else 15)
    bench_subset(5 if args.quick else 15)
    print("\n## Targets (issue 3)")
    w64 = summary[64][0]["warm"]
    w128 = summary[128][0]["warm"]
    print(f"   warm 64x64  <= 5 ms : {w64:.2f} ms  {'PASS' if w64 <= 5 else 'FAIL'}")
    peers = [r["warm"] for r in summary[64][1:]]
    if peers:
        ratio = min(peers) / w64
        print(f"   >= 7x faster than the faster peer (warm 64x64): {ratio:.1f}x  {'PASS' if ratio >= 7 else 'FAIL'}")
    print(f"   warm 128x128 <= 40 ms: {w128:.2f} ms  {'PASS' if w128 <= 40 else 'FAIL'}")


if __name__ == "__main__":
    main()
