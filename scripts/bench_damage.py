#!/usr/bin/env python
"""Benchmarks of the damage loop's building blocks (issue 17; numbers in BENCHMARKS.md).

``bench_rolling``: rolling contact with friction, ``sim_core.contact.solve_rolling``, on the 64 × 64 Hertz grid
of ``scripts/bench_contact.py`` (S1002 tread on the 60E1 crown: R_x = 0.46 m, R_y = 0.30 m, Q = 98.1 kN, steel,
cells over ±1.5a × ±1.5b, force-controlled), warm (numba compiled, kernels cached; every solve starts from
nothing). Per creepage case the medians over ``--repeats`` of

* ``solve_normal`` alone (the baseline, measured in the same run),
* ``solve_rolling(method="kalker")`` (normal + Kalker's exact steady rolling) and its ratio to the baseline
  (issue target ≤ 3 ×), with its Newton iterations; the same warm-started from the solution at a 2 % smaller
  creepage (``kalker_options={"warm_start": …}``, as in a sequence of load steps),
* ``solve_rolling(method="fastsim")`` and FASTSIM alone on the normal pressure (issue target ≤ 0.5 ms).

``bench_passage_overhead``: what the per-passage damage evaluation (:class:`sim_core.damage.PassageDamageRecorder`
on the default crossing grids: FASTSIM per contact patch, wear, ratcheting, FI_surf, the strip deposit) adds to a
``fast`` passage of the reference case (issue target ≤ 20 %): medians of alternating runs with and without the
recorder in the same process, one thread, everything warm; the ratio is taken in the same run.

``bench_loop``: the wall time of the damage loop (:func:`sim_core.damage.run_damage`) over ``--mgt`` MGT (default
65, the issue's reference loop; target ≤ 10 min on the 2-core machine) at ``fast`` fidelity with the default
traffic and ``--workers`` processes (default 2), from warm caches (the track model on disk). One run (a loop is
minutes, not milliseconds), with the baseline of the same run: the median time of one plain passage of the
reference case, so that the ratio loop / passage carries over between machines.

Single-threaded passages (thread counts pinned before numpy is imported, BLAS limited with ``sim_core.threads``).
Usage: ``python scripts/bench_damage.py [--only rolling,passage,loop] [--repeats N] [--quick] [--mgt MGT]
[--workers N] [--json FILE]``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS",
             "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim_core.contact import hertz_elliptic, solve_normal, solve_rolling  # noqa: E402
from sim_core.contact.fastsim import fastsim  # noqa: E402
from sim_core.threads import single_threaded_blas  # noqa: E402

#: Rolling-contact cases: name -> (ξ, η, φ [rad/m]), friction 0.3.
ROLLING_CASES = {
    "full adhesion (xi 1e-5)": (1e-5, 0.0, 0.0),
    "partial slip (xi -1e-3)": (-1e-3, 0.0, 0.0),
    "lateral + spin (eta -6e-4, phi 0.5)": (0.0, -6e-4, 0.5),
    "combined (-5e-4, 3e-4, 1.0)": (-5e-4, 3e-4, 1.0),
    "full slip (xi 0.05)": (0.05, 0.0, 0.0),
}
QUICK_CASES = ("partial slip (xi -1e-3)", "lateral + spin (eta -6e-4, phi 0.5)")
FRICTION = 0.3


def hertz_problem(n: int = 64, window: float = 1.5, Rx: float = 0.46, Ry: float = 0.30, force: float = 98.1e3):
    """The gap of the bench_contact Hertz case on an n × n grid over ±window·(a, b)."""
    hz = hertz_elliptic(Rx, Ry, force)
    dx, dy = 2 * window * hz.a / n, 2 * window * hz.b / n
    x = (np.arange(n) - (n - 1) / 2) * dx
    y = (np.arange(n) - (n - 1) / 2) * dy
    gap = x[None, :] ** 2 / (2 * Rx) + y[:, None] ** 2 / (2 * Ry)
    return gap, dx, dy, force


def _interleaved_medians_ms(fns: dict, repeats: int) -> tuple[dict, dict]:
    """Median time [ms] of each function, the functions timed in turn within every repeat (so that all see the
    same machine load: the ratios stay meaningful on a shared machine). Returns (medians, last results)."""
    out = {k: f() for k, f in fns.items()}  # warm-up (compilation, caches)
    times = {k: [] for k in fns}
    for _ in range(repeats):
        for k, f in fns.items():
            t0 = time.perf_counter()
            out[k] = f()
            times[k].append(time.perf_counter() - t0)
    return {k: 1e3 * float(np.median(v)) for k, v in times.items()}, out


def bench_rolling(repeats: int = 21, quick: bool = False, n: int = 64) -> dict:
    """Medians [ms] of solve_normal, solve_rolling (kalker, fastsim) and FASTSIM alone per creepage case; the
    baseline solve_normal is timed in the same loop as each case (interleaved)."""
    gap, dx, dy, force = hertz_problem(n)
    cases = {k: v for k, v in ROLLING_CASES.items() if not quick or k in QUICK_CASES}
    out = {"grid": [n, n], "friction": FRICTION, "repeats": repeats, "cases": {}}
    with single_threaded_blas():
        normal = solve_normal(gap, dx, dy, force=force)
        out["contact_cells"] = int(np.count_nonzero(normal.contact))
        base = []
        for name, creep in cases.items():
            # a neighbouring solution (creepage 2 % smaller) as the warm start, as in a sequence of load steps
            prev = solve_rolling(gap, dx, dy, force=force, creepage=tuple(0.98 * c for c in creep), friction=FRICTION,
                                 method="kalker").tangential  # fmt: skip
            fns = {
                "normal": lambda: solve_normal(gap, dx, dy, force=force),
                "kalker": lambda: solve_rolling(gap, dx, dy, force=force, creepage=creep, friction=FRICTION,
                                                method="kalker"),
                "kalker_warm": lambda: solve_rolling(gap, dx, dy, force=force, creepage=creep, friction=FRICTION,
                                                     method="kalker", kalker_options={"warm_start": prev}),
                "fastsim_rolling": lambda: solve_rolling(gap, dx, dy, force=force, creepage=creep,
                                                         friction=FRICTION, method="fastsim"),
                "fastsim": lambda: fastsim(normal.pressure, dx, dy, creepage=creep, friction=FRICTION),
            }  # fmt: skip
            t, res = _interleaved_medians_ms(fns, repeats)
            rk, rf = res["kalker"], res["fastsim_rolling"]
            base.append(t["normal"])
            out["cases"][name] = {
                "creepage": list(creep), "solve_normal_ms": t["normal"],
                "kalker_ms": t["kalker"], "kalker_ratio_to_normal": t["kalker"] / t["normal"],
                "kalker_iterations": rk.tangential.iterations, "kalker_converged": rk.tangential.converged,
                "kalker_fx_N": rk.fx, "kalker_fy_N": rk.fy, "kalker_slip_fraction": rk.tangential.slip_fraction,
                "kalker_warm_ms": t["kalker_warm"], "kalker_warm_ratio_to_normal": t["kalker_warm"] / t["normal"],
                "kalker_warm_iterations": res["kalker_warm"].tangential.iterations,
                "fastsim_rolling_ms": t["fastsim_rolling"], "fastsim_ms": t["fastsim"],
                "fastsim_fx_N": rf.fx, "fastsim_fy_N": rf.fy,
            }  # fmt: skip
        out["solve_normal_ms"] = float(np.median(base))
    return out


def print_rolling(res: dict) -> None:
    n = res["grid"][0]
    print(f"## Rolling contact, Hertz {n}x{n} cells over ±1.5a × ±1.5b ({res['contact_cells']} in contact), "
          f"μ = {res['friction']}, medians of {res['repeats']}, warm")
    print(f"   solve_normal (baseline, same run, timed in turn with every case): median "
          f"{res['solve_normal_ms']:.2f} ms")
    print(f"   {'case':38s} {'normal ms':>9s} {'kalker ms':>9s} {'/normal':>7s} {'iters':>5s} {'slip':>5s} "
          f"{'warm ms':>8s} {'/normal':>7s} {'iters':>5s} "
          f"{'fastsim ms':>10s} {'FASTSIM ms':>10s}  |F_t| kalker / fastsim [N]")
    for name, c in res["cases"].items():
        conv = "" if c["kalker_converged"] else " (not converged)"
        fk = math.hypot(c["kalker_fx_N"], c["kalker_fy_N"])
        ff = math.hypot(c["fastsim_fx_N"], c["fastsim_fy_N"])
        print(f"   {name:38s} {c['solve_normal_ms']:9.2f} {c['kalker_ms']:9.2f} {c['kalker_ratio_to_normal']:7.2f} "
              f"{c['kalker_iterations']:5d} {c['kalker_slip_fraction']:5.2f} {c['kalker_warm_ms']:8.2f} "
              f"{c['kalker_warm_ratio_to_normal']:7.2f} {c['kalker_warm_iterations']:5d} "
              f"{c['fastsim_rolling_ms']:10.2f} {c['fastsim_ms']:10.3f} {fk:9.0f} / {ff:<8.0f}{conv}")
    worst = max(c["kalker_ratio_to_normal"] for c in res["cases"].values())
    fs = max(c["fastsim_ms"] for c in res["cases"].values())
    print(f"   targets: kalker ≤ 3 × solve_normal (worst case here {worst:.1f} ×); FASTSIM ≤ 0.5 ms (worst {fs:.3f} ms)")


def bench_passage_overhead(repeats: int = 7, fidelity: str = "fast") -> dict:
    """Median wall time of a passage with and without the damage recorder, their ratio, and the recorder's own
    share (the ``observer`` timer) — see the module docstring."""
    from sim_core import Scenario, Simulator
    from sim_core.damage import DamageModel, PassageDamageRecorder, RailGrid
    from sim_core.threads import single_threaded_blas

    sc = Scenario(fidelity=fidelity)
    sim = Simulator()
    grids = RailGrid.crossing()
    model = DamageModel()

    def recorder():
        return PassageDamageRecorder(model, grids, speed=sc.speed, friction=0.3)

    with single_threaded_blas():
        sim.simulate(sc)  # builds/loads the track model, geometry and tables
        warm = recorder()
        sim.simulate(sc, observer=warm)  # compiles the recorder's kernels
        warm.result()
        plain, observed, evaluation, steps = [], [], [], 0
        for _ in range(repeats):
            t = time.perf_counter()
            sim.simulate(sc)
            plain.append(time.perf_counter() - t)
            rec = recorder()
            t = time.perf_counter()
            sim.simulate(sc, observer=rec)
            t1 = time.perf_counter()
            d = rec.result()
            t2 = time.perf_counter()
            observed.append(t2 - t)
            evaluation.append(t2 - t1)
            steps = d.observed_steps
    p, o = statistics.median(plain), statistics.median(observed)
    return {"fidelity": fidelity, "repeats": repeats, "observed_steps": steps, "passage_s": p,
            "passage_with_recorder_s": o, "ratio": o / p, "evaluation_s": statistics.median(evaluation),
            "ratio_of_fastest": min(observed) / min(plain), "target_ratio": 1.2}  # fmt: skip


def bench_loop(mgt: float = 65.0, workers: int = 2, repeats: int = 5) -> dict:
    """Wall time of the damage loop over ``mgt`` MGT (module docstring) and of one plain reference passage."""
    import tempfile

    from sim_core import Scenario, Simulator
    from sim_core.damage import DamageConfig, run_damage

    sim = Simulator()
    sc = Scenario(fidelity="fast")
    with single_threaded_blas():
        sim.simulate(sc)
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            sim.simulate(sc)
            times.append(time.perf_counter() - t)
    cfg = DamageConfig(mgt=mgt)
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        res = run_damage(cfg, out=Path(tmp) / "run", workers=workers, figures=False)
        wall = time.perf_counter() - t
    last = res.rows[-1]
    passage = statistics.median(times)
    return {"mgt": mgt, "workers": workers, "updates": len(res.rows) - 1,
            "passages": sum(r["passages"] + 1 for r in res.rows), "loop_s": wall, "passage_s": passage,
            "loop_over_passage": wall / passage, "target_s": 600.0,
            "nose_height_loss_m": last["nose_height_loss_m"], "wing_height_loss_m": last["wing_height_loss_m"],
            "settlement_max_m": last["settlement_max_m"]}  # fmt: skip


def bench_surface(repeats: int = 5) -> dict:
    """Median time to derive the rail surface of a damaged state (the crossing as built plus the wing rail's and
    the nose's height loss and the settlement irregularity: three ``DeviatedSurface`` layers), as every update of
    the loop does, and the same with the deviations evaluated point by point (``HeightDeviations.value``, the
    way before ``grid_value``)."""
    import statistics

    from sim_core import Simulator
    from sim_core.damage import DamageConfig
    from sim_core.damage.loop import DamageState, init_damage, surface_of
    from sim_core.damage.run import influence_of
    from sim_core.geometry.surfaces import DeviatedSurface, HeightDeviations, build_surface

    cfg = DamageConfig()
    grids = cfg.grids()
    st = init_damage(cfg, influence_of(cfg, Simulator()).sleeper_x)
    loss = {n: np.full(g.shape, 1e-4) for n, g in grids.items()}
    settled = 1e-3 * ((st.sleeper_x - st.sleeper_x[0]) / np.ptp(st.sleeper_x)) ** 2
    spec = surface_of(cfg, DamageState(1, 1.0, loss, {n: np.zeros(g.shape) for n, g in grids.items()},
                                       st.sleeper_x, settled, st.cycles))  # fmt: skip
    base = build_surface(cfg.rail_surface, cfg.layout)

    def derive(sp):
        return sp.derive(derive(sp.base)) if isinstance(sp, DeviatedSurface) else base

    def timed():
        out = []
        for _ in range(repeats):
            t = time.perf_counter()
            derive(spec)
            out.append(time.perf_counter() - t)
        return statistics.median(out)

    grid = timed()
    fast = HeightDeviations.grid_value
    HeightDeviations.grid_value = lambda self, xr, yc: self.value(
        np.broadcast_to(np.asarray(xr)[:, None], (len(xr), len(yc))),
        np.broadcast_to(np.asarray(yc)[None, :], (len(xr), len(yc))))  # the pointwise way, same values
    try:
        pointwise = timed()
    finally:
        HeightDeviations.grid_value = fast
    return {"repeats": repeats, "derive_s": grid, "derive_pointwise_s": pointwise, "speed_up": pointwise / grid}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", default="rolling,passage,surface,loop",
                    help="comma-separated parts: rolling, passage, surface, loop")
    ap.add_argument("--repeats", type=int, default=21, help="timed repeats per measurement (median), >= 1")
    ap.add_argument("--quick", action="store_true",
                    help="two creepage cases, 5 repeats unless --repeats is given, a 1-MGT loop unless --mgt")
    ap.add_argument("--mgt", type=float, default=None, help="tonnage of the loop benchmark [MGT] (default 65)")
    ap.add_argument("--workers", type=int, default=2, help="processes of the loop benchmark")
    ap.add_argument("--json", type=Path, default=None, help="also write the numbers to this JSON file")
    args = ap.parse_args(argv)
    given = argv if argv is not None else sys.argv[1:]
    repeats = args.repeats
    if args.quick and "--repeats" not in given:
        repeats = 5
    if repeats < 1:
        ap.error(f"--repeats must be >= 1, got {repeats}")
    parts = [p.strip() for p in args.only.split(",") if p.strip()]
    bad = sorted(set(parts) - {"rolling", "passage", "surface", "loop"})
    if bad or not parts:
        ap.error(f"--only takes rolling, passage, surface, loop; got {args.only!r}")
    if args.workers < 1:
        ap.error(f"--workers must be >= 1, got {args.workers}")
    mgt = args.mgt if args.mgt is not None else (1.0 if args.quick else 65.0)
    if not 0.0 < mgt <= 2000.0:
        ap.error(f"--mgt must lie in (0, 2000] MGT, got {mgt:g}")
    print("# damage-loop benchmarks (issue 17)")
    print(f"   machine: {platform.machine()}, {os.cpu_count()} CPUs visible, one thread per process; "
          f"python {platform.python_version()}, numpy {np.__version__}")
    res = {}
    if "rolling" in parts:
        res["rolling"] = bench_rolling(repeats=repeats, quick=args.quick)
        print_rolling(res["rolling"])
    if "passage" in parts:
        r = res["passage_overhead"] = bench_passage_overhead(min(repeats, 7))
        print(f"## Damage evaluation per passage ({r['fidelity']}, {r['observed_steps']} steps observed): median "
              f"{r['passage_s']:.3f} s without, {r['passage_with_recorder_s']:.3f} s with the damage recorder = "
              f"{r['ratio']:.2f} x (target <= {r['target_ratio']:g} x; fastest runs {r['ratio_of_fastest']:.2f} x), of "
              f"it {r['evaluation_s'] * 1e3:.1f} ms in "
              "PassageDamageRecorder.result()")  # fmt: skip
    if "surface" in parts:
        r = res["surface"] = bench_surface(min(repeats, 5))
        print(f"## A damaged state's rail surface (3 deviation layers): median {r['derive_s']:.3f} s with "
              f"HeightDeviations.grid_value, {r['derive_pointwise_s']:.3f} s point by point "
              f"({r['speed_up']:.1f} x)")  # fmt: skip
    if "loop" in parts:
        print(f"   running the damage loop over {mgt:g} MGT with {args.workers} worker(s) (≈ 3–4 min for 65 MGT "
              "on 2 cores) ...", flush=True)  # fmt: skip
        r = res["loop"] = bench_loop(mgt, args.workers, repeats=min(repeats, 5))
        print(f"## Damage loop, {r['mgt']:g} MGT at fast fidelity, {r['workers']} worker(s): {r['loop_s']:.0f} s "
              f"(target <= {r['target_s']:.0f} s for 65 MGT) = {r['loop_over_passage']:.0f} reference passages of "
              f"{r['passage_s']:.3f} s; {r['updates']} updates, {r['passages']} passages; nose height loss "
              f"{r['nose_height_loss_m'] * 1e3:.2f} mm, wing rail {r['wing_height_loss_m'] * 1e3:.2f} mm, "
              f"settlement {r['settlement_max_m'] * 1e3:.2f} mm")  # fmt: skip
    if args.json is not None:
        from sim_core.serialize import dumps

        args.json.write_text(dumps(res))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
