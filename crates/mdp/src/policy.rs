//! QMDP over a Q table (FORMULATION sections 2 and 6).
//!
//! With state uncertainty the belief is a small weighted set of state samples; the value of an
//! action is `Q(b, a) = sum_i w_i * Q(s_i, a)`, each `Q(s_i, a)` interpolated over every
//! continuous axis of the table **including tau** (the tau values are a continuous last axis,
//! clamped beyond the first and last layer; discrete axes are exact). The advisory is the
//! argmax over the allowed actions (rewards are negative costs: higher is better).

use std::ops::Deref;

use crate::error::MdpError;
use crate::grid::{Interpolants, RectilinearGrid};
use crate::table::QTable;

/// A set of allowed actions (at most 64), for coordination: the actions incompatible with the
/// other aircraft's sense are removed before the argmax.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ActionMask(u64);

impl ActionMask {
    /// All of the first `n_actions` actions allowed.
    pub fn all(n_actions: usize) -> Self {
        assert!(
            n_actions <= 64,
            "an action mask holds at most 64 actions, got {n_actions}"
        );
        Self(if n_actions == 64 {
            u64::MAX
        } else {
            (1u64 << n_actions) - 1
        })
    }

    /// No action allowed.
    pub fn none() -> Self {
        Self(0)
    }

    /// Exactly the listed actions allowed.
    pub fn only(actions: &[usize]) -> Self {
        actions.iter().fold(Self::none(), |m, &a| m.allow(a))
    }

    /// This mask with `action` allowed.
    pub fn allow(self, action: usize) -> Self {
        assert!(
            action < 64,
            "action {action} does not fit in an action mask"
        );
        Self(self.0 | 1 << action)
    }

    /// This mask with `action` forbidden.
    pub fn forbid(self, action: usize) -> Self {
        assert!(
            action < 64,
            "action {action} does not fit in an action mask"
        );
        Self(self.0 & !(1 << action))
    }

    /// `true` if `action` is allowed.
    pub fn allows(self, action: usize) -> bool {
        action < 64 && self.0 >> action & 1 == 1
    }

    /// The raw bits (bit `a` set = action `a` allowed).
    pub fn bits(self) -> u64 {
        self.0
    }
}

/// The best allowed action: the highest Q value among the actions `mask` allows, ties broken by
/// the lowest action index (so COC, action 0 in every casx logic, wins ties); NaN values are
/// never chosen. `None` if no allowed action has a non-NaN value.
pub fn best_action(q: &[f64], mask: ActionMask) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (a, &v) in q.iter().enumerate() {
        if !mask.allows(a) || v.is_nan() {
            continue;
        }
        match best {
            Some((_, b)) if v <= b => {}
            _ => best = Some((a, v)),
        }
    }
    best.map(|(a, _)| a)
}

/// QMDP over a table held by `T` (`&QTable`, `Arc<QTable>`, `Box<QTable>`, ...).
#[derive(Debug, Clone)]
pub struct QmdpPolicy<T: Deref<Target = QTable>> {
    table: T,
    /// The state axes plus tau (see [`QTable::tau_grid`]).
    grid: RectilinearGrid,
}

impl<T: Deref<Target = QTable>> QmdpPolicy<T> {
    /// A policy over `table`.
    pub fn new(table: T) -> Result<Self, MdpError> {
        let grid = table.tau_grid()?;
        Ok(Self { table, grid })
    }

    /// The table.
    pub fn table(&self) -> &QTable {
        &self.table
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.table.n_actions()
    }

    /// The interpolation grid: the state axes, then tau.
    pub fn grid(&self) -> &RectilinearGrid {
        &self.grid
    }

    /// `out[a] = sum_i w_i * Q(s_i, a)` over the belief samples `(w_i, coords_i)`, where
    /// `coords_i` holds one coordinate per state axis followed by tau (seconds). The weights are
    /// used as given (normally they sum to 1). `out.len()` must be the number of actions.
    pub fn q_values(&self, belief: &[(f64, &[f64])], out: &mut [f64]) -> Result<(), MdpError> {
        let n_actions = self.table.n_actions();
        if out.len() != n_actions {
            return Err(MdpError::DimensionMismatch {
                what: "QMDP output",
                expected: n_actions,
                got: out.len(),
            });
        }
        out.fill(0.0);
        let values = self.table.values();
        let mut interp = Interpolants::new();
        for &(weight, coords) in belief {
            if coords.len() != self.grid.dims() {
                return Err(MdpError::DimensionMismatch {
                    what: "belief sample coordinates (state axes, then tau)",
                    expected: self.grid.dims(),
                    got: coords.len(),
                });
            }
            self.grid.interpolants(coords, &mut interp);
            for (corner, w) in interp.iter() {
                let w = weight * w;
                let q = &values[corner * n_actions..(corner + 1) * n_actions];
                for (o, &v) in out.iter_mut().zip(q) {
                    *o += w * f64::from(v);
                }
            }
        }
        Ok(())
    }

    /// The Q values of one state (`coords`: state axes, then tau).
    pub fn q_values_at(&self, coords: &[f64], out: &mut [f64]) -> Result<(), MdpError> {
        self.q_values(&[(1.0, coords)], out)
    }

    /// The QMDP advisory over `belief` among the actions `mask` allows (see [`best_action`]).
    /// Allocation-free for up to 64 actions.
    pub fn advise(
        &self,
        belief: &[(f64, &[f64])],
        mask: ActionMask,
    ) -> Result<Option<usize>, MdpError> {
        let mut q = [0.0f64; 64];
        let q = &mut q[..self.n_actions()];
        self.q_values(belief, q)?;
        Ok(best_action(q, mask))
    }
}
