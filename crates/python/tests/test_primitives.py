"""Dmp and Spline: shapes, imitation, rollouts and their scores, bad input."""

import numpy as np
import pytest

import motorskill as ms


def demo(T=101, D=3):
    t = np.linspace(0.0, 1.0, T)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5  # minimum jerk
    starts = np.array([0.0, 1.0, -0.5])[:D]
    goals = np.array([1.0, -1.0, 0.5])[:D]
    # A bump starting and ending at rest, as a DMP does.
    Y = starts + np.outer(s, goals - starts) + 0.1 * np.sin(np.pi * t)[:, None] ** 2
    return t, Y


def test_dmp_shapes_and_defaults():
    dmp = ms.Dmp([0.0, 1.0], [1.0, 0.0], n_basis=8, duration=0.5, dt=0.01)
    assert (dmp.num_dofs, dmp.params_per_dof, dmp.num_params) == (2, 8, 16)
    assert dmp.num_steps == 51 and dmp.dt == 0.01
    assert dmp.weights.shape == (2, 8) and not dmp.weights.any()
    r = dmp.rollout()
    assert r["q"].shape == (51, 2) and r["t"].shape == (51,)
    np.testing.assert_allclose(r["q"][0], [0.0, 1.0])
    dmp.weights = np.ones(16)
    assert dmp.weights.shape == (2, 8) and dmp.weights.all()
    dmp.goals = [2.0, 3.0]
    np.testing.assert_array_equal(dmp.goals, [2.0, 3.0])
    assert dmp.weights.all(), "changing the goals keeps the weights"


def test_imitation_reproduces_the_demonstration():
    t, Y = demo()
    dmp = ms.Dmp.from_demonstration(t, Y, n_basis=30)
    np.testing.assert_array_equal(dmp.starts, Y[0])
    np.testing.assert_array_equal(dmp.goals, Y[-1])
    q = dmp.rollout()["q"]
    assert q.shape == Y.shape
    assert np.abs(q - Y).max() < 0.02
    other = ms.Dmp(np.zeros(3), np.ones(3), n_basis=30)
    w = other.imitate(t, Y)
    assert w.shape == (3, 30)
    np.testing.assert_allclose(other.rollout()["q"], q, atol=1e-9)


def test_spline_imitation_and_straight_line_start():
    sp = ms.Spline([0.0], [1.0])
    assert sp.num_params == 10 and sp.weights.shape == (1, 10)
    q = sp.rollout()["q"][:, 0]
    assert abs(q[-1] - 1.0) < 1e-2
    t, Y = demo(D=1)
    sp.imitate(t, Y)
    assert np.abs(sp.rollout()["q"][:101] - Y).max() < 0.05


def test_exploring_rollouts_and_scores():
    dmp = ms.Dmp([0.0, 0.0], [1.0, 1.0], n_basis=5)
    a = dmp.explore(0.5, n=8, seed=2)
    assert a["q"].shape == (8, 101, 2) and a["scores"].shape == (8, 101, 10)
    b = dmp.explore(0.5, n=3, seed=2)
    np.testing.assert_array_equal(a["q"][:3], b["q"])
    assert not np.array_equal(a["q"][0], a["q"][1])
    # Scores are exact: psi_k = B_k^T eps_k / sigma^2 with eps = qdd - mean;
    # averaged over many rollouts they vanish (E[score] = 0).
    many = dmp.explore(0.5, n=2000, seed=5)["scores"].sum(axis=1)
    assert np.abs(many.mean(axis=0)).max() < 4 * many.std(axis=0).max() / np.sqrt(2000)
    shared = dmp.explore([0.5, 1.0], n=1, seed=2, shared_noise=True)
    noise = shared["qdd"][0] - dmp.rollout()["qdd"]
    np.testing.assert_allclose(noise[0, 1], 2 * noise[0, 0])
    batch = dmp.rollouts(np.zeros((4, 2, 5)))
    assert batch["q"].shape == (4, 101, 2)


def test_bad_input_names_the_problem():
    with pytest.raises(ValueError, match=r"goals has length 1, expected 2"):
        ms.Dmp([0.0, 1.0], [1.0])
    with pytest.raises(ValueError, match=r"goals must be a 1-D array"):
        ms.Dmp([0.0], [[1.0]])
    with pytest.raises(ValueError, match="goals holds a non-finite value at index 0"):
        ms.Dmp([0.0], [np.inf])
    with pytest.raises(ValueError, match="invalid num_basis"):
        ms.Dmp([0.0], [1.0], n_basis=1)
    dmp = ms.Dmp([0.0], [1.0], n_basis=5)
    with pytest.raises(ValueError, match=r"weights has shape \(4,\), expected \(1, 5\) or \(5,\)"):
        dmp.weights = np.zeros(4)
    with pytest.raises(TypeError, match="weights must hold real numbers"):
        dmp.weights = np.array(["x"] * 5)
    with pytest.raises(ValueError, match="invalid sigma"):
        dmp.explore(-1.0)
    t, Y = demo(D=1)
    with pytest.raises(ValueError, match="the times are not equally spaced"):
        dmp.imitate(t**2, Y)
    with pytest.raises(ValueError, match=r"Y has shape \(50, 1\), expected \(101, D\)"):
        dmp.imitate(t, Y[:50])
