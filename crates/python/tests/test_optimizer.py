"""Ask/tell: pycma's convention, the loop's random streams, bad input."""

import numpy as np
import pytest

import motorskill as ms


def sphere(x):
    return float(np.sum(x * x))


def run(opt, f):
    while not opt.stop():
        X = opt.ask()
        opt.tell(X, [f(x) for x in X])
    return opt


@pytest.mark.parametrize("name", ["cmaes", "pibb", "power", "pgpe", "more", "reps"])
def test_every_parameter_space_method_improves_a_sphere(name):
    x0 = np.full(5, 2.0)
    opt = run(ms.Optimizer(name, x0, 0.5, seed=1, popsize=10, max_evaluations=600), sphere)
    assert opt.evaluations == 600
    assert opt.stop_reason == "max_evaluations"
    assert opt.best_cost < 0.5 * sphere(x0), (name, opt.best_cost)
    assert opt.best_x.shape == (5,)
    assert sphere(opt.best_x) == opt.best_cost


def test_cmaes_reaches_1e_8_on_the_10d_sphere():
    opt = run(ms.Optimizer("cmaes", np.ones(10), 0.5, seed=0, popsize=10, ftarget=1e-8), sphere)
    assert opt.stop_reason == "ftarget"
    assert opt.best_cost <= 1e-8
    # pycma needs about 1 500 evaluations here; ours are within a few per cent.
    assert 800 < opt.evaluations < 2500


def test_ask_is_a_population_and_repeats_until_told():
    opt = ms.Optimizer("cmaes", np.zeros(3), 0.3, seed=4, popsize=7)
    X = opt.ask()
    assert X.shape == (7, 3) and X.dtype == np.float64
    assert opt.popsize == 7 and opt.dim == 3 and opt.name == "cmaes"
    np.testing.assert_array_equal(opt.ask(), X)
    opt.tell(X, np.arange(7.0))
    assert opt.iteration == 1 and opt.evaluations == 7
    assert not np.array_equal(opt.ask(), X)


def test_same_seed_same_populations_other_seed_others():
    def trace(seed):
        opt = ms.Optimizer("pibb", np.zeros(4), 1.0, seed=seed, popsize=6)
        out = []
        for _ in range(5):
            X = opt.ask()
            out.append(X.copy())
            opt.tell(X, [sphere(x - 1) for x in X])
        return np.array(out)

    np.testing.assert_array_equal(trace(3), trace(3))
    assert not np.array_equal(trace(3), trace(4))


def test_ask_equals_what_learn_evaluates():
    # ms.learn drives the estimators crate's loop itself; with the same seed
    # its batches must be the Optimizer's populations, bit for bit.
    seen = []

    def task(X):
        if len(X) > 1:
            seen.append(np.array(X))
        return [-sphere(x - 0.5) for x in X]

    res = ms.learn(task, "cmaes", sigma=0.4, x0=np.zeros(6), budget=100, seed=9, popsize=10)
    opt = ms.Optimizer("cmaes", np.zeros(6), 0.4, seed=9, popsize=10)
    for batch in seen:
        X = opt.ask()
        np.testing.assert_array_equal(X, batch)
        opt.tell(X, [sphere(x - 0.5) for x in X])
    assert len(seen) == 10
    np.testing.assert_array_equal(opt.mean, res.theta)


def test_unknown_method_and_option_name_the_problem():
    with pytest.raises(ValueError, match=r"unknown method `cma-es` \(expected one of"):
        ms.Optimizer("cma-es", np.zeros(2), 1.0)
    with pytest.raises(ValueError, match="invalid option tolx: cmaes has no such option"):
        ms.Optimizer("cmaes", np.zeros(2), 1.0, tolx=1e-9)
    with pytest.raises(ValueError, match="enac explores on the actions"):
        ms.Optimizer("enac", np.zeros(2), 1.0)
    with pytest.raises(ValueError, match="invalid option sigma"):
        ms.Optimizer("cmaes", np.zeros(2), -1.0)
    with pytest.raises(TypeError, match="invalid option active: expected a number or True/False"):
        ms.Optimizer("cmaes", np.zeros(2), 1.0, active="yes")
    # The catalog's options and rules, as on the command line.
    with pytest.raises(ValueError, match="fd does not sample a search distribution"):
        ms.Optimizer("fd", np.zeros(2), 1.0)
    with pytest.raises(ValueError, match="invalid option epsilon: pgpe has no such option"):
        ms.Optimizer("pgpe", np.zeros(2), 1.0, epsilon=0.1)
    assert ms.Optimizer("pgpe", np.zeros(2), 1.0, alpha=0.2).ask().shape[1] == 2
    assert set(ms.methods()[0]) == {"cmaes", "pibb", "power", "pgpe", "more", "reps"}


def test_bad_shapes_dtypes_and_nan_costs():
    with pytest.raises(ValueError, match=r"x0 must be a 1-D array, found shape \(2, 2\)"):
        ms.Optimizer("cmaes", np.zeros((2, 2)), 1.0)
    with pytest.raises(TypeError, match="x0 must hold real numbers, found dtype complex128"):
        ms.Optimizer("cmaes", np.zeros(3, dtype=complex), 1.0)
    with pytest.raises(ValueError, match="x0 holds a non-finite value at index 1"):
        ms.Optimizer("cmaes", [0.0, np.nan], 1.0)
    opt = ms.Optimizer("cmaes", np.zeros(3), 1.0, popsize=6)
    with pytest.raises(ValueError, match="tell without ask"):
        opt.tell(np.zeros((6, 3)), np.zeros(6))
    X = opt.ask()
    with pytest.raises(ValueError, match=r"costs has length 5, expected 6"):
        opt.tell(X, np.zeros(5))
    with pytest.raises(ValueError, match=r"costs must be a 1-D array, found shape \(6, 1\)"):
        opt.tell(X, np.zeros((6, 1)))
    with pytest.raises(ValueError, match="costs holds a non-finite value at index 2"):
        opt.tell(X, [0, 1, np.nan, 3, 4, 5])
    with pytest.raises(TypeError, match="costs must hold real numbers"):
        opt.tell(X, np.array(["a"] * 6))
    with pytest.raises(ValueError, match=r"solutions has shape \(6, 2\), expected \(n, 3\)"):
        opt.tell(X[:, :2], np.zeros(6))
    Y = X.copy()
    Y[1, 0] += 1
    with pytest.raises(ValueError, match="solution 1 is not the one asked"):
        opt.tell(Y, np.zeros(6))
    # Integer costs are real numbers; a list of arrays works too.
    opt.tell(list(X), np.arange(6))
    assert opt.evaluations == 6
