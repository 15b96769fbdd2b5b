#!/usr/bin/env python3
"""motorskill from Python against pycma and movement_primitives, side by side in one run.

1. CMA-ES: ``motorskill.Optimizer("cmaes")`` against pycma's ``CMAEvolutionStrategy``
   on the same numpy objectives (10-D sphere and ellipsoid, population 10, x0 = 1,
   sigma0 = 0.5, target 1e-8), over SEEDS seeds each: the optimizer's wall time per
   generation (ask + tell, the objective's own time excluded, measured per call with
   perf_counter) and the evaluations to reach 1e-8 (median and range).
2. DMP: one-shot imitation of a 7-DOF demonstration plus 1 000 rollouts of the
   imitated weights perturbed in weight space (noise-free, both libraries), and
   motorskill's 1 000 exploring rollouts with their scores (noise on the
   accelerations, Eq. 10), against movement_primitives' ``DMP.imitate`` and
   ``open_loop`` (its default RK4 integration at int_dt = 1 ms, and at
   int_dt = dt = 10 ms like ours).

Needs `pip install ./crates/python cma movement_primitives pytransform3d`.
Prints a Markdown table; run: `python3 crates/python/benchmarks/compare.py`.
"""

import platform
import statistics
import sys
import time

import numpy as np

import motorskill as ms

try:
    import cma
    from movement_primitives.dmp import DMP
except ImportError as e:  # pragma: no cover - environment problem
    print(f"compare.py: needs `pip install cma movement_primitives pytransform3d` ({e})", file=sys.stderr)
    sys.exit(2)

DIM = 10
POPSIZE = 10
SIGMA0 = 0.5
FTARGET = 1e-8
SEEDS = range(1, 11)
ELLIPSOID_SCALE = 10.0 ** (6.0 * np.arange(DIM) / (DIM - 1))


def sphere(X):
    return np.sum(X * X, axis=1)


def ellipsoid(X):
    return np.sum(ELLIPSOID_SCALE * X * X, axis=1)


def run_ours(f, seed):
    opt = ms.Optimizer("cmaes", np.ones(DIM), SIGMA0, seed=seed, popsize=POPSIZE, ftarget=FTARGET,
                       max_evaluations=100_000)
    spent, generations = 0.0, 0
    while True:
        t0 = time.perf_counter()
        if opt.stop():
            break
        X = opt.ask()
        spent += time.perf_counter() - t0
        costs = f(X)
        t0 = time.perf_counter()
        opt.tell(X, costs)
        spent += time.perf_counter() - t0
        generations += 1
    return opt.evaluations, spent / generations, opt.best_cost


def run_pycma(f, seed):
    es = cma.CMAEvolutionStrategy(np.ones(DIM), SIGMA0, {
        "popsize": POPSIZE, "seed": seed, "ftarget": FTARGET, "verbose": -9, "maxfevals": 100_000})
    spent, generations = 0.0, 0
    while True:
        t0 = time.perf_counter()
        if es.stop():
            break
        X = es.ask()
        spent += time.perf_counter() - t0
        costs = f(np.asarray(X))
        t0 = time.perf_counter()
        es.tell(X, list(costs))
        spent += time.perf_counter() - t0
        generations += 1
    return es.result.evaluations, spent / generations, es.result.fbest


def cmaes_table():
    rows = []
    for name, f in [("sphere", sphere), ("ellipsoid", ellipsoid)]:
        ours = [run_ours(f, s) for s in SEEDS]
        theirs = [run_pycma(f, s) for s in SEEDS]
        for who, res in [("motorskill", ours), ("pycma", theirs)]:
            if any(r[2] > FTARGET for r in res):
                print(f"compare.py: {who} missed 1e-8 on the {name}", file=sys.stderr)
                sys.exit(1)
        e_ours = statistics.median(r[0] for r in ours)
        e_theirs = statistics.median(r[0] for r in theirs)
        g_ours = statistics.median(r[1] for r in ours) * 1e6
        g_theirs = statistics.median(r[1] for r in theirs) * 1e6
        rows.append((name, g_ours, g_theirs, e_ours, e_theirs,
                     (min(r[0] for r in ours), max(r[0] for r in ours)),
                     (min(r[0] for r in theirs), max(r[0] for r in theirs))))
    print(f"### CMA-ES, {DIM}-D, population {POPSIZE}, sigma0 {SIGMA0}, target {FTARGET:g}, "
          f"{len(SEEDS)} seeds (medians)\n")
    print("| function | ask+tell per generation, motorskill | pycma | ratio | evaluations to 1e-8, motorskill | pycma | ratio |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, go, gt, eo, et, ro, rt in rows:
        print(f"| {name} | {go:.1f} µs | {gt:.1f} µs | 1/{gt / go:.0f} | {eo:.0f} ({ro[0]}–{ro[1]}) | "
              f"{et:.0f} ({rt[0]}–{rt[1]}) | {eo / et:.2f} |")
    print()


def demonstration(T=101, D=7):
    t = np.linspace(0.0, 1.0, T)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    starts = np.linspace(-0.5, 0.5, D)
    goals = np.linspace(1.0, -0.2, D)
    Y = starts + np.outer(s, goals - starts) + 0.2 * np.sin(np.pi * t)[:, None] * np.linspace(0.3, 1.0, D)
    return t, Y


def best_of(fn, repeat):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def dmp_table():
    t, Y = demonstration()
    n, sigma = 1000, 1.0
    rng = np.random.default_rng(0)

    def ours_noise_free():
        dmp = ms.Dmp.from_demonstration(t, Y, n_basis=10)
        W = dmp.weights[None] + sigma * rng.standard_normal((n, 7, 10))
        return dmp.rollouts(W)["q"]

    def ours_exploring():
        dmp = ms.Dmp.from_demonstration(t, Y, n_basis=10)
        return dmp.explore(sigma, n=n, seed=1)["q"]

    def theirs(int_dt):
        def run():
            dmp = DMP(n_dims=7, execution_time=1.0, dt=0.01, n_weights_per_dim=10, int_dt=int_dt)
            dmp.imitate(t, Y)
            w0 = dmp.get_weights()
            out = []
            for _ in range(n):
                dmp.set_weights(w0 + sigma * rng.standard_normal(w0.shape))
                out.append(dmp.open_loop()[1])
            return out
        return run

    q = ours_noise_free()
    assert q.shape == (n, 101, 7)
    times = {
        "motorskill, noise-free": best_of(ours_noise_free, 5),
        "motorskill, exploring (with scores)": best_of(ours_exploring, 5),
        "movement_primitives, int_dt = 10 ms": best_of(theirs(0.01), 1),
        "movement_primitives, int_dt = 1 ms (default)": best_of(theirs(0.001), 1),
    }
    base = times["movement_primitives, int_dt = 10 ms"]
    print(f"### DMP: 7 DOF, 10 weights each, 101 steps: imitation + {n} rollouts (best of 5 for motorskill, 1 run for movement_primitives)\n")
    print("| implementation | wall time | movement_primitives (10 ms) / this |")
    print("| --- | --- | --- |")
    for k, v in times.items():
        print(f"| {k} | {v * 1e3:.2f} ms | {base / v:.0f}× |")
    print()


def main():
    import os
    print(f"python {platform.python_version()}, numpy {np.__version__}, cma {cma.__version__}, "
          f"motorskill {ms.__version__}, {platform.machine()}, {os.cpu_count()} cores\n")
    cmaes_table()
    dmp_table()


if __name__ == "__main__":
    main()
