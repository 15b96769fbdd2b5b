"""Type stubs of motorskill (the Rust extension motorskill._motorskill)."""

import os
from typing import Callable, Optional, Sequence, Tuple, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

__version__: str

Array = NDArray[np.float64]

def methods() -> Tuple[list[str], list[str]]:
    """The method names: (parameter-space methods for Optimizer and learn,
    the paper's five for learn; reinforce, gpomdp, enac, enac-tv need a policy)."""

class Optimizer:
    """Ask/tell optimizer over one of motorskill's parameter-space methods
    (cmaes, pibb, power, pgpe, more, reps), minimising costs.

    With the same seed, the populations asked are exactly the parameter
    vectors ``motorskill learn`` evaluates with that method: the method's
    random stream of update i is ChaCha8 seeded with ``seed`` on stream
    ``(i << 32) | 0xFFFFFFFF``.

    Method options (keyword arguments) are those of the method catalog that
    ``motorskill learn`` reads: pgpe takes ``alpha`` (its fixed learning
    rate); the others take none beyond ``sigma0`` and ``popsize``. An unknown
    option is a ValueError naming it.
    """

    def __init__(
        self,
        name: str,
        x0: ArrayLike,
        sigma0: float,
        *,
        seed: int = 0,
        popsize: Optional[int] = None,
        batch: Optional[int] = None,
        max_evaluations: Optional[int] = None,
        ftarget: Optional[float] = None,
        **options: Union[float, int, bool],
    ) -> None:
        """Starts ``name`` at the mean ``x0`` (1-D) with initial step size
        ``sigma0``; ``popsize`` (or ``batch``) solutions per ask (default:
        the method's); ``stop()`` is true after ``max_evaluations``
        (default 10**6) or once a cost is at most ``ftarget``."""
    def ask(self) -> Array:
        """The population of the next update, a (popsize, dim) array.
        Asking again before telling returns the same population."""
    def tell(self, solutions: ArrayLike, costs: ArrayLike) -> None:
        """Tells the costs (1-D, minimised, finite) of the population of the
        last ask(), in the order asked, and updates the method."""
    def stop(self) -> bool:
        """True once the run should stop (see ``stop_reason``)."""
    @property
    def stop_reason(self) -> Optional[str]:
        """``"max_evaluations"``, ``"ftarget"`` or None."""
    @property
    def best_x(self) -> Optional[Array]:
        """The best solution told so far (None before the first tell)."""
    @property
    def best_cost(self) -> float:
        """Its cost (inf before the first tell)."""
    @property
    def evaluations(self) -> int:
        """Evaluations told so far."""
    @property
    def iteration(self) -> int:
        """Updates made so far."""
    @property
    def mean(self) -> Array:
        """The current mean of the search distribution (the loop's theta)."""
    @property
    def dim(self) -> int:
        """Number of parameters."""
    @property
    def popsize(self) -> int:
        """Solutions per ask."""
    @property
    def name(self) -> str:
        """The method's name."""

class Policy:
    """Several DOFs of one movement representation with their weights: the
    base class of Dmp and Spline. Trajectory dicts hold ``t`` (S,), ``q``,
    ``qd``, ``qdd`` ((S, D), or (n, S, D) for a batch) and, when exploring,
    ``scores`` (n, S, K): the exact scores of Eq. 10's Gaussian policy."""

    @property
    def num_dofs(self) -> int:
        """Number of degrees of freedom D."""
    @property
    def params_per_dof(self) -> int:
        """Weights per DOF N."""
    @property
    def num_params(self) -> int:
        """All parameters K = D * N."""
    @property
    def num_steps(self) -> int:
        """Steps S of a rollout."""
    @property
    def dt(self) -> float:
        """Time step in seconds."""
    @property
    def t(self) -> Array:
        """Time of every step, (S,)."""
    @property
    def weights(self) -> Array:
        """The weights, (D, N) (a copy; assign (D, N) or (K,) to change them)."""
    @weights.setter
    def weights(self, value: ArrayLike) -> None: ...
    @property
    def starts(self) -> Array:
        """Start position of every DOF, (D,)."""
    @starts.setter
    def starts(self, value: ArrayLike) -> None: ...
    @property
    def goals(self) -> Array:
        """Goal of every DOF, (D,)."""
    @goals.setter
    def goals(self, value: ArrayLike) -> None: ...
    def imitate(self, t: ArrayLike, y: ArrayLike) -> Array:
        """One-shot imitation (Section 5.2, footnote 12): sets starts and
        goals to the first and last rows of ``y`` (T, D), fits the weights to
        the demonstration (``t`` (T,) equally spaced) and returns them (D, N)."""
    def rollout(self, weights: Optional[ArrayLike] = None) -> dict[str, Array]:
        """The noise-free rollout of ``weights`` (default: the policy's)."""
    def rollouts(self, weights: ArrayLike) -> dict[str, Array]:
        """Noise-free rollouts of a batch of weights, (n, D, N) or (n, K),
        run in parallel."""
    def explore(
        self,
        sigma: Union[float, Sequence[float], ArrayLike],
        n: int = 1,
        *,
        seed: int = 0,
        weights: Optional[ArrayLike] = None,
        shared_noise: bool = False,
    ) -> dict[str, Array]:
        """``n`` exploring rollouts with white noise of standard deviation
        ``sigma`` (one number or one per DOF) on the accelerations (Eq. 10);
        rollout m draws from ChaCha8 seeded with ``seed`` on stream m;
        ``shared_noise`` draws one normal per step for all DOFs (Section 5.2)."""

class Dmp(Policy):
    """Multi-DOF dynamic movement primitives sharing one canonical system
    (Appendix, Eqs. A.1-A.7; Section 5.2), weights initially zero."""

    def __init__(
        self,
        starts: ArrayLike,
        goals: ArrayLike,
        *,
        n_basis: int = 10,
        duration: float = 1.0,
        dt: float = 0.01,
        steps: Optional[int] = None,
    ) -> None:
        """A movement of ``duration`` seconds (tau = 0.5 / duration)
        tabulated every ``dt`` for ``steps`` steps (default duration/dt + 1)."""
    @classmethod
    def from_demonstration(
        cls,
        t: ArrayLike,
        y: ArrayLike,
        *,
        n_basis: int = 10,
        dt: Optional[float] = None,
        steps: Optional[int] = None,
    ) -> "Dmp":
        """A DMP imitating the demonstration ``y`` (T, D) at times ``t`` (T,):
        its duration, time step (default), starts and goals."""

class Spline(Policy):
    """One cubic spline per DOF through segments - 1 inner nodes (position
    and velocity each), tracked by a PD controller (Eq. 8, Section 5.1);
    weights start on the straight line from start to goal."""

    def __init__(
        self,
        starts: ArrayLike,
        goals: ArrayLike,
        *,
        segments: int = 6,
        duration: float = 1.0,
        dt: float = 0.01,
        steps: Optional[int] = None,
        kp: float = 400.0,
        kd: float = 40.0,
    ) -> None:
        """Splines of ``segments`` segments over ``duration`` seconds."""

class Rollouts:
    """One batch of rollouts as a task of ``learn`` sees it."""

    theta: Array
    """Parameters of every rollout, (n, K)."""
    t: Array
    """Time of every step, (S,)."""
    q: Array
    """Desired positions, (n, S, D)."""
    qd: Array
    """Desired velocities, (n, S, D)."""
    qdd: Array
    """Desired accelerations (with the exploration noise), (n, S, D)."""
    exploring: bool
    """True when the accelerations carry exploration noise."""
    def __len__(self) -> int:
        """Number of rollouts n."""

class LearnResult:
    """The outcome of ``learn``."""

    theta: Array
    """Final parameters, (K,)."""
    final_return: float
    """Noise-free return of the final parameters."""
    rollouts: int
    """Learning rollouts used."""
    iterations: int
    """Updates made."""
    stopped: bool
    """Whether the callback stopped the run."""
    history_rollouts: Array
    """Rollouts used at every update (the start first)."""
    history_returns: Array
    """Noise-free return at every update (the start first)."""
    log: Optional["os.PathLike[str]"]
    """The MCAP log written (a pathlib.Path), or None."""

Task = Callable[[Union[Rollouts, Array]], ArrayLike]

def learn(
    task: Task,
    method: str = "enac",
    *,
    sigma: float,
    policy: Optional[Policy] = None,
    x0: Optional[ArrayLike] = None,
    budget: int = 1000,
    seed: int = 0,
    batch: Optional[int] = None,
    popsize: Optional[int] = None,
    pegasus: bool = False,
    shared_noise: bool = False,
    callback: Optional[Callable[[int, int, float, Array], Optional[bool]]] = None,
    log: Optional[Union[str, "os.PathLike[str]"]] = None,
    **options: Union[float, int, bool],
) -> LearnResult:
    """Learns with ``method`` on a Python ``task`` through the loop of
    Table 1, within ``budget`` rollouts.

    The task is called once per update with the whole batch: a ``Rollouts``
    of the policy's trajectories when ``policy`` is given, else an (n, K)
    array of parameter vectors; it returns the returns (maximised), (n,), or
    per-step rewards (n, S). It is also called with a batch of one for the
    noise-free return of every update's theta. ``sigma`` is the exploration
    (sigma on the accelerations for reinforce, gpomdp, enac, enac-tv; sigma0
    for the parameter-space methods; delta for fd). The paper's gradient
    methods need ``alpha`` (fixed step, Eq. 11) or ``epsilon`` (KL bound,
    Eq. 35). ``callback(iteration, rollouts, noise_free_return, theta)``
    runs after every update; returning True stops the run. ``log`` writes the
    run's MCAP log with the command line's observer (one iteration record and
    the rollout returns per update, settings, results; Foxglove opens it). An
    exception raised by the task (or the callback, or Ctrl-C) stops the run and
    propagates; the log is then kept as a partial one (beside an existing
    file, as NAME.partial.mcap), with the error in its results.
    """
