"""learn: the loop on a Python task, with exceptions from the task."""

import numpy as np
import pytest

import motorskill as ms


def via_task(via=0.8):
    """Reward: pass through `via` half-way, small accelerations (the via-point benchmark's shape)."""

    def task(batch):
        q, qdd = batch.q[:, :, 0], batch.qdd[:, :, 0]
        return -1e3 * (q[:, 50] - via) ** 2 - 1e-7 * (qdd**2).sum(axis=1)

    return task


def test_enac_learns_with_a_dmp_and_batches_per_update():
    dmp = ms.Dmp([0.0], [1.0], n_basis=6)
    calls = []
    task = via_task()

    def counting(batch):
        assert isinstance(batch, ms.Rollouts)
        calls.append(len(batch))
        return task(batch)

    res = ms.learn(counting, "enac", sigma=10.0, epsilon=1.0, policy=dmp, budget=600, seed=1, batch=20)
    assert res.rollouts == 600 and res.iterations == 30
    assert calls.count(20) == 30, "one call per update with the whole batch"
    assert res.final_return > 0.01 * res.history_returns[0], (res.history_returns[0], res.final_return)
    assert res.history_returns.shape == (31,)


def test_parameter_space_method_on_vectors_and_same_seed_same_result():
    def task(X):
        return -np.sum((X - 1.0) ** 2, axis=1)

    a = ms.learn(task, "pgpe", sigma=0.5, x0=np.zeros(4), budget=400, seed=3)
    b = ms.learn(task, "pgpe", sigma=0.5, x0=np.zeros(4), budget=400, seed=3)
    np.testing.assert_array_equal(a.theta, b.theta)
    assert a.final_return > -0.5


def test_callback_stops_the_run():
    seen = []

    def cb(i, rollouts, j, theta):
        seen.append(i)
        return i >= 3

    res = ms.learn(lambda X: -np.sum(X**2, axis=1), "cmaes", sigma=1.0, x0=np.ones(3), callback=cb)
    assert res.stopped and res.iterations == 3 and seen == [0, 1, 2, 3]


class Boom(Exception):
    pass


def test_a_raising_task_stops_the_run_with_its_exception():
    n = []

    def task(X):
        n.append(len(X))
        if len(n) == 4:
            raise Boom("simulator exploded")
        return -np.sum(X**2, axis=1)

    with pytest.raises(Boom, match="simulator exploded"):
        ms.learn(task, "cmaes", sigma=1.0, x0=np.ones(3), budget=1000)
    assert len(n) == 4, "the run stopped at the exception"

    dmp = ms.Dmp([0.0], [1.0], n_basis=4)

    def bad(batch):
        raise KeyError("joint")

    with pytest.raises(KeyError):
        ms.learn(bad, "enac", sigma=1.0, alpha=0.1, policy=dmp)


def test_bad_returns_and_arguments_name_the_problem():
    dmp = ms.Dmp([0.0], [1.0], n_basis=4)
    with pytest.raises(ValueError, match=r"the task returned a non-finite return for rollout 0 \(NaN\)"):
        ms.learn(lambda b: np.full(len(b), np.nan), "enac", sigma=1.0, alpha=0.1, policy=dmp)
    with pytest.raises(ValueError, match=r"the task returned shape \(3,\), expected \(15,\)"):
        ms.learn(lambda b: np.zeros(3) if len(b) > 1 else [0.0], "enac", sigma=1.0, alpha=0.1, policy=dmp)
    with pytest.raises(TypeError, match="the task's returns must hold real numbers"):
        ms.learn(lambda b: ["a"] * len(b), "enac", sigma=1.0, alpha=0.1, policy=dmp)
    with pytest.raises(ValueError, match="enac explores on the actions and needs policy="):
        ms.learn(lambda X: X[:, 0], "enac", sigma=1.0, alpha=0.1, x0=np.zeros(2))
    with pytest.raises(ValueError, match="enac needs a step size"):
        ms.learn(lambda b: np.zeros(len(b)), "enac", sigma=1.0, policy=dmp)
    with pytest.raises(ValueError, match=r"x0 has shape \(3,\), expected \(4,\)"):
        ms.learn(lambda b: np.zeros(len(b)), "cmaes", sigma=1.0, policy=dmp, x0=np.zeros(3))
    with pytest.raises(ValueError, match="x0 is needed without a policy"):
        ms.learn(lambda X: X[:, 0], "cmaes", sigma=1.0)
    with pytest.raises(ValueError, match=r"invalid option rollouts \(budget\)"):
        ms.learn(lambda X: X[:, 0], "cmaes", sigma=1.0, x0=np.zeros(2), budget=3)
    with pytest.raises(TypeError, match="task must be callable"):
        ms.learn(42, "cmaes", sigma=1.0, x0=np.zeros(2))


MCAP_MAGIC = b"\x89MCAP0\r\n"


def test_mcap_log_of_a_run_and_of_a_raising_task(tmp_path):
    path = tmp_path / "run.mcap"
    res = ms.learn(lambda X: -np.sum(X**2, axis=1), "cmaes", sigma=1.0, x0=np.ones(3), budget=60,
                   log=str(path))
    assert res.log == path
    data = path.read_bytes()
    assert data.startswith(MCAP_MAGIC) and data.endswith(MCAP_MAGIC)
    assert b"/iteration" in data and b"final_return" in data

    calls = []

    def task(X):
        calls.append(1)
        if len(calls) == 5:
            raise Boom("simulator exploded")
        return -np.sum(X**2, axis=1)

    with pytest.raises(Boom):
        ms.learn(task, "cmaes", sigma=1.0, x0=np.ones(3), budget=600, log=str(path))
    # The finished log is kept; the failed run's goes beside it, finished, with the error.
    partial = tmp_path / "run.partial.mcap"
    assert path.read_bytes() == data
    kept = partial.read_bytes()
    assert kept.startswith(MCAP_MAGIC) and kept.endswith(MCAP_MAGIC)
    assert b"simulator exploded" in kept and b"/iteration" in kept
    with pytest.raises(ValueError, match="cannot|directory|No such"):
        ms.learn(task, "cmaes", sigma=1.0, x0=np.ones(3), log=str(tmp_path / "missing" / "x.mcap"))
