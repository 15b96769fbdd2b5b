//! The linear-Gaussian policy interface (docs/definition.md §1).

/// A 1-DOF motor primitive whose mean desired acceleration is affine in θ:
/// `μ_k = a_k(state) + B_k θ` (docs/definition.md §1), together with the plant it drives.
///
/// For both representations of the paper, `B_k = ∂μ_k/∂θ` does not depend on
/// the visited state: the DMP's canonical system (Eqs. A.1–A.2) is autonomous and
/// the spline is indexed by time. Implementations therefore precompute one row
/// of `B` per step and [`LinearPolicy::jacobian`] returns it; the state enters
/// only through the offset `a_k`.
pub trait LinearPolicy {
    /// The state that evolves under the applied acceleration.
    type State: Clone;

    /// Number of parameters K (length of θ).
    fn num_params(&self) -> usize;
    /// Number of steps for which the policy is defined (H + 1 in docs/definition.md §2).
    fn num_steps(&self) -> usize;
    /// Time step in seconds.
    fn dt(&self) -> f64;
    /// State at k = 0.
    fn initial_state(&self) -> Self::State;
    /// Offset `a_k` of the mean acceleration at step `k` and state `state`.
    fn offset(&self, k: usize, state: &Self::State) -> f64;
    /// Row `B_k = ∂μ_k/∂θ` (length K) at step `k`.
    fn jacobian(&self, k: usize) -> &[f64];
    /// Applies acceleration `u` for one step (explicit Euler, docs/definition.md §2).
    fn advance(&self, state: &mut Self::State, u: f64);
    /// Position and velocity `(q, q̇)` of a state.
    fn kinematics(&self, state: &Self::State) -> (f64, f64);

    /// Mean acceleration `μ_k = a_k + B_k θ` (docs/definition.md §1).
    #[inline]
    fn mean(&self, k: usize, state: &Self::State, theta: &[f64]) -> f64 {
        self.offset(k, state) + dot(self.jacobian(k), theta)
    }
}

/// Dot product of two equally long slices.
#[inline]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    debug_assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
