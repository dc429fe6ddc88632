//! Table queries one state at a time, as `casx policy` and the Python package make them: the
//! query columns of each dimension, the checks every row passes, and the lookup with or without
//! the table's `[online]` settings. One implementation, so both give the same bits.
//!
//! With the online settings ([`OnlineLogic::policy`] with `raw = false`) a row is looked up as the
//! online logic looks up one belief sample: overflow scaling, the similar-speed blend, and the
//! alert threshold on a first alert (`prev_adv` COC), which with `online.first_alert_lead_s` is
//! looked up at the state projected that far ahead along straight lines (and `tau_s` shortened by
//! as much, down to 0). A `tau_s` beyond the last layer, or a speed
//! or horizontal range beyond the last range cut, is no threat: the advisory is COC and the Q
//! values are the plain lookup (the last layer for tau). `raw = true` is the plain lookup and
//! argmax of the table alone (COC beyond the last tau layer).

use crate::online::{Dimension, OnlineLogic, RelativeState, best_action};
use casx_mdp::model::MAX_AXES;
use rayon::prelude::*;

/// A batch at least this large runs in table order ([`OnlineLogic::table_order_key`]).
const TABLE_ORDER_MIN: usize = 4096;
/// Queries per parallel work item.
const QUERIES_PER_CHUNK: usize = 1024;

/// The query columns of a dimension's tables, in order; the last, `prev_adv`, is the previous
/// advisory (a name in `casx policy`'s CSV, an action index in the Python package).
pub fn policy_columns(dimension: Dimension) -> &'static [&'static str] {
    match dimension {
        Dimension::Vertical => &["h_ft", "v_own_fps", "v_int_fps", "tau_s", "prev_adv"],
        Dimension::Speed | Dimension::Horizontal => &[
            "r_ft",
            "theta_rad",
            "psi_rad",
            "v_own_fps",
            "v_int_fps",
            "tau_s",
            "prev_adv",
        ],
    }
}

/// One checked query row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PolicyQuery {
    /// The relative state (the fields of the dimension's columns; the others are 0).
    pub state: RelativeState,
    /// Time to the dimension's conflict (s).
    pub tau_s: f64,
    /// The previous advisory's action index.
    pub prev: usize,
}

impl PolicyQuery {
    /// Check one row: `numbers` holds the values of [`policy_columns`] without `prev_adv`, in
    /// order, and `prev` the previous advisory's index (checked by the caller). The error says
    /// which column is wrong and why.
    pub fn new(dimension: Dimension, numbers: &[f64], prev: usize) -> Result<Self, String> {
        let names = policy_columns(dimension);
        let expected = names.len() - 1;
        if numbers.len() != expected {
            return Err(format!(
                "{} values for the {expected} columns {}",
                numbers.len(),
                names[..expected].join(",")
            ));
        }
        for (&name, &x) in names.iter().zip(numbers) {
            if !x.is_finite() {
                return Err(format!("column `{name}`: {x} is not finite"));
            }
        }
        let pi = std::f64::consts::PI + 1e-9;
        let check = |ok: bool, what: &str| if ok { Ok(()) } else { Err(what.to_string()) };
        match dimension {
            Dimension::Vertical => {
                let &[h, v_own, v_int, tau] = numbers else {
                    unreachable!("length checked above")
                };
                check(tau >= 0.0, "tau_s must be >= 0")?;
                check(
                    v_own.abs() <= 1000.0 && v_int.abs() <= 1000.0,
                    "vertical rates beyond +-1000 ft/s are not physical",
                )?;
                let state = RelativeState {
                    h_ft: h,
                    own_vertical_rate_fps: v_own,
                    int_vertical_rate_fps: v_int,
                    ..Default::default()
                };
                Ok(Self {
                    state,
                    tau_s: tau,
                    prev,
                })
            }
            Dimension::Speed | Dimension::Horizontal => {
                let &[r, theta, psi, v_own, v_int, tau] = numbers else {
                    unreachable!("length checked above")
                };
                check(r >= 0.0, "r_ft must be >= 0")?;
                check(theta.abs() <= pi, "theta_rad must be within [-pi, pi]")?;
                check(psi.abs() <= pi, "psi_rad must be within [-pi, pi]")?;
                check(v_own >= 0.0 && v_int >= 0.0, "speeds must be >= 0")?;
                check(tau >= 0.0, "tau_s must be >= 0")?;
                let state = RelativeState {
                    r_ft: r,
                    theta_rad: theta,
                    psi_rad: psi,
                    v_own_fps: v_own,
                    v_int_fps: v_int,
                    ..Default::default()
                };
                Ok(Self {
                    state,
                    tau_s: tau,
                    prev,
                })
            }
        }
    }
}

impl OnlineLogic {
    /// The previous-advisory index a query row gives as a number (the Python package's
    /// `prev_adv`): an integer in `0..n_actions`.
    pub fn prev_from_number(&self, x: f64) -> Result<usize, String> {
        let n = self.n_actions();
        if x.is_finite() && x >= 0.0 && x.fract() == 0.0 && x < n as f64 {
            return Ok(x as usize);
        }
        let names: Vec<String> = self
            .advisories()
            .iter()
            .enumerate()
            .map(|(i, a)| format!("{i} {}", a.name))
            .collect();
        Err(format!(
            "column `prev_adv`: {x} is not an action index of this table (0..{}: {})",
            n - 1,
            names.join(", ")
        ))
    }

    /// The position in the table of the values a query reads first: the linear index of its
    /// cell's lower corner (state axes, then tau). Running a batch of queries in the order of this
    /// key turns random reads of a large table into a near-sequential sweep (pages and cache
    /// lines are shared by neighbours); each query's result does not depend on the order.
    pub fn table_order_key(&self, query: &PolicyQuery) -> u64 {
        let mut coords = [0.0; MAX_AXES];
        let n = self.table_coordinates(&query.state, query.prev, query.tau_s, &mut coords);
        self.tau_grid().cell_index(&coords[..n]) as u64
    }

    /// The advisory and the Q values (`q`, one per action) of one query row (see the module
    /// docs); `raw` skips the `[online]` settings.
    pub fn policy(&self, query: &PolicyQuery, raw: bool, q: &mut [f64]) -> usize {
        let (mut state, mut tau, prev) = (query.state, query.tau_s, query.prev);
        // A first alert is decided where the aircraft will be when the response starts.
        // A row with an advisory in force is read as an alert long established.
        let lead = if raw {
            0.0
        } else {
            self.response_lead_s(prev, f64::INFINITY)
        };
        if lead > 0.0 {
            state = state.projected(lead);
            tau = (tau - lead).max(0.0);
        }
        let state = &state;
        let threat = !raw && self.state_q(state, prev, tau, q);
        if !threat {
            let mut coords = [0.0; MAX_AXES];
            let n = self.table_coordinates(state, prev, tau, &mut coords);
            self.q_at(&coords[..n], q);
        }
        if raw && tau <= self.tau_max_s() {
            best_action(q, None)
        } else if threat {
            self.choose(q, prev, None)
        } else {
            0
        }
    }
}

impl OnlineLogic {
    /// [`OnlineLogic::policy`] for every query, in parallel on the current rayon pool: the
    /// advisory of query `i` into `advisories[i]`, its Q values into `q[i * n_actions ..]` when
    /// `q` is given. A large batch runs in table order (results in query order, the same bits as
    /// one query at a time).
    ///
    /// # Panics
    /// When `advisories` or `q` does not have one entry (`n_actions` entries) per query.
    pub fn policy_batch(
        &self,
        queries: &[PolicyQuery],
        raw: bool,
        advisories: &mut [usize],
        q: Option<&mut [f64]>,
    ) {
        let n_actions = self.n_actions();
        assert_eq!(advisories.len(), queries.len(), "one advisory per query");
        if let Some(q) = &q {
            assert_eq!(
                q.len(),
                queries.len() * n_actions,
                "n_actions Q values per query"
            );
        }
        if queries.len() < TABLE_ORDER_MIN || u32::try_from(queries.len()).is_err() {
            self.policy_in_order(queries, raw, advisories, q);
            return;
        }
        // One u64 per query, the key above the query's index (the key's low bits dropped when
        // it does not fit in 32: a coarser order, as good for locality): sorting plain integers
        // is about twice as fast as sorting (key, index) pairs.
        let key_bits = u64::BITS - (self.tau_grid().len() as u64).leading_zeros();
        let key_shift = key_bits.saturating_sub(32);
        let mut order: Vec<u64> = queries
            .par_iter()
            .enumerate()
            .map(|(i, query)| ((self.table_order_key(query) >> key_shift) << 32) | i as u64)
            .collect();
        order.par_sort_unstable();
        let index_of = |packed: u64| (packed & u64::from(u32::MAX)) as usize;
        let mut sorted_q = q.as_ref().map(|_| vec![0.0f64; queries.len() * n_actions]);
        // A work item first gathers its queries, in table order, into a buffer its thread reuses:
        // read from the original slice inside the lookups, every query would be a cache miss of
        // its own in the lookup's dependency chain (and a gathered copy of the whole batch costs
        // page faults). Its advisories replace the keys above the indices in `order`.
        let run = |(batch, scratch): &mut (Vec<PolicyQuery>, Vec<f64>),
                   slots: &mut [u64],
                   mut q: Option<&mut [f64]>| {
            batch.clear();
            batch.extend(slots.iter().map(|&p| queries[index_of(p)]));
            for (k, (slot, query)) in slots.iter_mut().zip(batch.iter()).enumerate() {
                let out = match q.as_deref_mut() {
                    Some(q) => &mut q[k * n_actions..(k + 1) * n_actions],
                    None => &mut scratch[..],
                };
                let advisory = self.policy(query, raw, out) as u64;
                *slot = (advisory << 32) | (*slot & u64::from(u32::MAX));
            }
        };
        let init = || {
            (
                Vec::with_capacity(QUERIES_PER_CHUNK),
                vec![0.0f64; n_actions],
            )
        };
        match sorted_q.as_deref_mut() {
            Some(sorted_q) => order
                .par_chunks_mut(QUERIES_PER_CHUNK)
                .zip(sorted_q.par_chunks_mut(QUERIES_PER_CHUNK * n_actions))
                .for_each_init(init, |buffers, (slots, q)| run(buffers, slots, Some(q))),
            None => order
                .par_chunks_mut(QUERIES_PER_CHUNK)
                .for_each_init(init, |buffers, slots| run(buffers, slots, None)),
        }
        for &p in &order {
            advisories[index_of(p)] = (p >> 32) as usize;
        }
        if let (Some(q), Some(sorted_q)) = (q, sorted_q) {
            for (k, &p) in order.iter().enumerate() {
                let i = index_of(p);
                q[i * n_actions..(i + 1) * n_actions]
                    .copy_from_slice(&sorted_q[k * n_actions..(k + 1) * n_actions]);
            }
        }
    }

    /// The queries in their order, chunked over the rayon pool.
    fn policy_in_order(
        &self,
        queries: &[PolicyQuery],
        raw: bool,
        advisories: &mut [usize],
        q: Option<&mut [f64]>,
    ) {
        let n_actions = self.n_actions();
        let run = |chunk: usize, adv: &mut [usize], mut q: Option<&mut [f64]>| {
            let mut scratch = vec![0.0; n_actions];
            for (k, a) in adv.iter_mut().enumerate() {
                let query = &queries[chunk * QUERIES_PER_CHUNK + k];
                let out = match q.as_deref_mut() {
                    Some(q) => &mut q[k * n_actions..(k + 1) * n_actions],
                    None => &mut scratch[..],
                };
                *a = self.policy(query, raw, out);
            }
        };
        match q {
            Some(q) => advisories
                .par_chunks_mut(QUERIES_PER_CHUNK)
                .zip(q.par_chunks_mut(QUERIES_PER_CHUNK * n_actions))
                .enumerate()
                .for_each(|(c, (adv, q))| run(c, adv, Some(q))),
            None => advisories
                .par_chunks_mut(QUERIES_PER_CHUNK)
                .enumerate()
                .for_each(|(c, adv)| run(c, adv, None)),
        }
    }
}
