//! The finite-horizon layered MDP traits (FORMULATION section 2).
//!
//! An MDP is described by four small capabilities, one required method each, so that a logic
//! implements exactly what it has and the solver states what it needs:
//!
//! - [`StateSpace`]: the rectilinear state grid (continuous and discrete axes; tau is *not* an axis).
//! - [`ActionSpace`]: the named actions.
//! - [`Transition`]: weighted successor samples of a (state, action) pair, as points in state
//!   coordinates; the solver interpolates each sample over the grid corners.
//! - [`Reward`]: the reward of a (state, action) pair in a given tau layer.
//!
//! [`LayeredMdp`] is the blanket combination the solver takes.
//!
//! States are passed to the MDP as coordinates (`&[f64]`, one per grid axis, discrete axes as their
//! integer index), never as aircraft types: this crate knows nothing about aircraft.

use crate::grid::RectilinearGrid;

/// Maximum number of grid axes a casx MDP may have.
pub const MAX_AXES: usize = 8;

/// One weighted successor sample: a point in state coordinates and its probability.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SuccessorSample {
    /// Probability of this sample; the samples of one (state, action) pair sum to 1.
    pub weight: f64,
    /// Coordinates of the successor, one per grid axis (only the first `axes` entries are used);
    /// discrete axes hold their integer index.
    pub point: [f64; MAX_AXES],
}

/// The states of an MDP: a rectilinear grid over its state variables.
pub trait StateSpace {
    /// The state grid (continuous and discrete axes).
    fn state_grid(&self) -> &RectilinearGrid;
}

/// The actions of an MDP.
pub trait ActionSpace {
    /// Action names, in action-index order (for example `["COC", "WL", "WR", "SL", "SR"]`).
    fn action_names(&self) -> &[String];
}

/// The transition model: weighted successor samples of (state, action).
pub trait Transition {
    /// Append the successor samples of taking `action` in the state at `state` (coordinates,
    /// one per grid axis) to `out`. `out` is cleared by the caller.
    fn successors(&self, state: &[f64], action: usize, out: &mut Vec<SuccessorSample>);

    /// `true` when the action changes only the discrete axes of the successors (the continuous
    /// part depends on the state alone), as in the HorizontalCAS/VerticalCAS formulations where
    /// the new advisory only becomes the next state's previous advisory. The solver may then
    /// share one interpolated successor row among all actions. Default: `false`.
    fn action_changes_only_discrete_axes(&self) -> bool {
        false
    }
}

/// The reward model (higher is better; costs are negative).
pub trait Reward {
    /// Reward of taking `action` in the state at `state` in tau layer `tau_index`
    /// (0 = the last step before the horizon).
    fn reward(&self, state: &[f64], action: usize, tau_index: usize) -> f64;

    /// The first tau layer `k` from which the reward no longer depends on the layer:
    /// `reward(s, a, t) == reward(s, a, k)` for every `t >= k` (HorizontalCAS: `Some(1)`, the NMAC
    /// term only counts at tau = 0). The solver then computes those rewards once instead of once
    /// per layer. Default: `None` (every layer may differ).
    fn reward_constant_from_layer(&self) -> Option<usize> {
        None
    }
}

/// A finite-horizon layered MDP: everything the backward-induction solver needs.
pub trait LayeredMdp: StateSpace + ActionSpace + Transition + Reward + Sync {}

impl<T: StateSpace + ActionSpace + Transition + Reward + Sync> LayeredMdp for T {}
