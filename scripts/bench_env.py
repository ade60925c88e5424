#!/usr/bin/env python3
"""Benchmark of the crossing_env environments (issue 6 targets: wing_rail ≥ 1 step/s at default fidelity on one
core; a pad_stiffness step ≤ 5 s uncached, ≤ 1.5 s for a stiffness seen before; AsyncVectorEnv scaling on 2 cores;
issue 18: a CrossingMaintenance-v0 step ≤ 5 s at fast on one core).

Every process uses one thread (numba/BLAS thread counts = 1). The single-env sections are pinned to one CPU;
the vector section runs on two. Each env uses its default settings (random scenarios, the paper's
stretch 37.2–57.2 m) at ``--fidelity`` (default "default"). Medians over ``--steps`` timed steps after a warm-up step
(track model loaded, numba compiled). Pad-stiffness timings: *uncached* = a stiffness never seen in memory or on
disk (random values, continuous scale), *seen (memory)* = the same stiffness again in the same env, *seen
(disk)* = the same stiffness in a fresh env whose simulator loads it from ``$CROSSING_SIM_CACHE``.

Maintenance section (``--sections maintenance``): ``CrossingMaintenance-v0`` at its defaults (fast fidelity — the
env's own, whatever ``--fidelity`` says —, 5 MGT a step, 4 passages an update, at most 2 updates a step) over the
first ``--maintenance-steps`` steps of an episode (the early steps are the expensive ones: the damage rates are
highest on the crossing as built, so the adaptive step splits them), doing nothing, then a weld restoration and a
tamping (which bring those rates back) and more steps; the median and the largest step, against the reset
(an evaluation of the crossing as built) — and the same on the baseline study's cheaper settings.

Usage: python scripts/bench_env.py [--fidelity default|fast] [--steps N] [--vector-steps N] [--json PATH] [--quick]
       [--sections wing_rail,pad_stiffness,both,vector,maintenance] [--maintenance-steps N]
"""

from __future__ import annotations

import os

for _v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_v] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import shutil  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import gymnasium as gym  # noqa: E402

import crossing_env  # noqa: E402,F401  (registers the ids)
from crossing_env import DEFAULT_ENV_ID, CrossingDesignEnv  # noqa: E402
from sim_core.cache import default_cache_dir  # noqa: E402

ALL_CPUS = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []


def pin(n: int) -> str:
    try:
        os.sched_setaffinity(0, set(ALL_CPUS[:n]))
        return f"cpus {sorted(os.sched_getaffinity(0))}"
    except (AttributeError, OSError):
        return "not pinned"


def timed_steps(env, actions, seed: int) -> tuple[list[float], list[float]]:
    """Wall time of reset+step for each action, and the time spent simulating (the evaluation's wall time)."""
    step_t, sim_t = [], []
    for i, a in enumerate(actions):
        t0 = time.perf_counter()
        env.reset(seed=seed + i)
        _, _, _, _, info = env.step(a)
        step_t.append(time.perf_counter() - t0)
        sim_t.append(info["evaluation"].wall_time)
    return step_t, sim_t


def med(v) -> float:
    return float(np.median(v))


def bench_wing(a, n, rng, out):
    env = CrossingDesignEnv("wing_rail", fidelity=a.fidelity)
    t0 = time.perf_counter()
    timed_steps(env, [np.zeros(6, np.float32)], 100)
    warm = time.perf_counter() - t0
    acts = [rng.uniform(-1, 1, 6).astype(np.float32) for _ in range(n)]
    st, sim = timed_steps(env, acts, 0)
    out["wing_rail"] = {"warmup_s": warm, "step_s": st, "simulate_s": sim}
    print(f"wing_rail       warm-up {warm:6.2f} s | step median {med(st):5.2f} s = {1 / med(st):5.2f} steps/s "
          f"(simulation {med(sim):5.2f} s, env overhead {med(st) - med(sim):5.3f} s)")  # fmt: skip


def scratch_cache() -> Path:
    """A temporary cache directory holding hard links to the current cache's entries (the nominal track models),
    so that the uncached pad re-analyses of the benchmark do not pile up in the real cache."""
    src = default_cache_dir()
    tmp = Path(tempfile.mkdtemp(prefix="bench-env-cache-", dir=src.parent if src is not None else None))
    if src is not None and src.is_dir():
        for sub in (p for p in src.iterdir() if p.is_dir()):
            (tmp / sub.name).mkdir()
            for f in sub.iterdir():
                try:
                    os.link(f, tmp / sub.name / f.name)
                except OSError:
                    shutil.copy2(f, tmp / sub.name / f.name)
    return tmp


def bench_pad(a, n, out):
    cache = scratch_cache()
    try:
        _bench_pad(a, n, out, str(cache))
    finally:
        shutil.rmtree(cache, ignore_errors=True)


def _bench_pad(a, n, out, cache: str):
    env = CrossingDesignEnv("pad_stiffness", fidelity=a.fidelity, pad_levels=None, cache=cache)
    timed_steps(env, [np.zeros(1, np.float32)], 100)
    fresh = np.random.default_rng(int.from_bytes(os.urandom(8), "little"))  # never-seen stiffnesses
    pads = [np.array([fresh.uniform(-0.95, 0.95)], np.float32) for _ in range(n)]
    unc, unc_sim = timed_steps(env, pads, 0)
    mem, _ = timed_steps(env, pads, 0)
    env2 = CrossingDesignEnv("pad_stiffness", fidelity=a.fidelity, pad_levels=None, cache=cache)
    disk, _ = timed_steps(env2, pads, 0)
    stiff = [env.design_space.pad_stiffness(float(p[0])) for p in pads]
    out["pad_stiffness"] = {"uncached_s": unc, "seen_memory_s": mem, "seen_disk_s": disk, "stiffness_N_per_m": stiff}
    print(f"pad_stiffness   uncached median {med(unc):5.2f} s | seen (memory) {med(mem):5.2f} s | "
          f"seen (disk) {med(disk):5.2f} s")  # fmt: skip


def bench_both(a, n, rng, out):
    """Pad levels seen before (warmed first), random wing-rail designs."""
    env = CrossingDesignEnv("both", fidelity=a.fidelity)
    levels = [-1.0, -1 / 3, 1 / 3]  # 60, 120, 240 kN/mm: warmed first
    timed_steps(env, [np.array([0.0] * 6 + [u], np.float32) for u in levels], 100)
    acts = [np.concatenate([rng.uniform(-1, 1, 6), [levels[i % 3]]]).astype(np.float32) for i in range(n)]
    st, sim = timed_steps(env, acts, 0)
    out["both"] = {"step_s": st, "simulate_s": sim}
    print(f"both            step median {med(st):5.2f} s = {1 / med(st):5.2f} steps/s (pad levels seen before)")


def bench_vector(a, rng, out):
    """AsyncVectorEnv with 2 workers against one env, on 2 cores (passages per second)."""
    print(f"# vector section: {pin(2)}")
    res = {}
    for label, num, mode in (("sync x1", 1, "sync"), ("async x2", 2, "async")):
        vec = gym.make_vec(DEFAULT_ENV_ID, num_envs=num, vectorization_mode=mode,
                           fidelity=a.fidelity)  # fmt: skip
        vec.reset(seed=list(range(num)))
        vec.step(np.zeros((num, 6), np.float32))  # warm-up (workers load the track model)
        times = []
        for _ in range(a.vector_steps):
            # one-shot episodes: every step terminates and the next step auto-resets; two steps = one passage each
            acts = rng.uniform(-1, 1, (num, 6)).astype(np.float32)
            t0 = time.perf_counter()
            vec.step(acts)
            vec.step(acts)
            times.append(time.perf_counter() - t0)
        vec.close()
        thr = num / med(times)
        res[label] = {"num_envs": num, "passages_per_s": thr, "time_s": times}
        print(f"{label:15s} {thr:5.2f} passages/s (median over {a.vector_steps} vector steps)")
    res["speedup"] = res["async x2"]["passages_per_s"] / res["sync x1"]["passages_per_s"]
    out["vector"] = res
    print(f"async x2 / sync x1 speed-up {res['speedup']:.2f}x on {min(2, len(ALL_CPUS))} cores")


def bench_maintenance(a, out):
    """CrossingMaintenance-v0 steps on one core (module docstring)."""
    from crossing_env.maintenance import CrossingMaintenanceEnv

    res = {}
    for label, kw in (("defaults", {}), ("study (10 MGT, 2 samples, ≤ 2 updates)",
                                          {"step_mgt": 10.0, "samples": 2, "max_updates": 2})):
        env = CrossingMaintenanceEnv(**kw)
        env.reset(seed=0)  # warm-up: track model, numba — and two steps: the first damaged surface compiles its paths
        env.step(np.array([0, 0, 0]))
        env.step(np.array([0, 0, 0]))
        t0 = time.perf_counter()
        env.reset(seed=1)
        reset = time.perf_counter() - t0
        n = a.maintenance_steps
        plan = [np.array([0, 0, 0])] * (n // 2) + [np.array([2, 1, 0])] + [np.array([0, 0, 0])] * (n - n // 2 - 1)
        times, updates = [], []
        for act in plan:
            t0 = time.perf_counter()
            _, _, term, trunc, info = env.step(act)
            times.append(time.perf_counter() - t0)
            updates.append(info["updates"])
            if term or trunc:
                break
        res[label] = {"reset_s": reset, "step_s": times, "updates": updates, "kwargs": kw}
        print(f"maintenance {label:36s} reset {reset:5.2f} s | step median {med(times):5.2f} s, max {max(times):5.2f} s "
              f"({min(updates)}–{max(updates)} updates a step, {len(times)} steps)")  # fmt: skip
    out["maintenance"] = res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fidelity", default="default")
    ap.add_argument("--steps", type=int, default=5, help="timed steps per measurement (default 5)")
    ap.add_argument("--vector-steps", type=int, default=4, help="timed vector steps (default 4)")
    ap.add_argument("--json", type=Path, default=None, help="write the numbers as JSON here")
    ap.add_argument("--quick", action="store_true", help="smoke run: fidelity fast, 1 step, 1 vector step")
    ap.add_argument("--sections", default="wing_rail,pad_stiffness,both,vector,maintenance",
                    help="comma-separated subset of wing_rail,pad_stiffness,both,vector,maintenance (default: all)")
    ap.add_argument("--maintenance-steps", type=int, default=8, help="steps of the maintenance episode (default 8)")
    a = ap.parse_args(argv)
    if a.quick:
        a.fidelity, a.steps, a.vector_steps, a.maintenance_steps = "fast", 1, 1, 2
    n = a.steps
    sections = set(a.sections.split(","))
    unknown = sections - {"wing_rail", "pad_stiffness", "both", "vector", "maintenance"}
    if unknown:
        ap.error(f"unknown section(s) {sorted(unknown)}")
    rng = np.random.default_rng(0)
    out: dict = {"fidelity": a.fidelity, "steps": n, "python": platform.python_version(), "cpus": len(ALL_CPUS)}
    print(f"# bench_env  python {platform.python_version()}  fidelity={a.fidelity}  threads=1  "
          f"cache={os.environ.get('CROSSING_SIM_CACHE', '~/.cache/crossing-sim')}")  # fmt: skip
    print(f"# single-env sections: {pin(1)}")

    if "wing_rail" in sections:
        bench_wing(a, n, rng, out)
    if "pad_stiffness" in sections:
        bench_pad(a, n, out)
    if "both" in sections:
        bench_both(a, n, rng, out)
    if "maintenance" in sections:
        bench_maintenance(a, out)
    if "vector" in sections:
        bench_vector(a, rng, out)
    if a.json:
        a.json.write_text(json.dumps(out, indent=2, allow_nan=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
