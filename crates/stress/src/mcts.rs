//! Monte Carlo tree search with progressive widening over disturbance seeds (RLESCAS,
//! POMDPStressTesting's seed-action MCTS), one seed per block of `block_s` seconds (second `k`
//! flies `Seed(splitmix64(seed ^ k))`). A node is the sequence of seeds from the start (the
//! simulator is deterministic given them, so it is a state); its children are seeds,
//! at most `ceil(k n^alpha)` of them after `n` visits, a new one drawn from the iteration's
//! stream when the bound allows. Each iteration descends by UCB, adds one child, rolls out with
//! fresh seeds to the end (or the NMAC), and backs the whole flight's reward up the path. Each
//! iteration is one simulation from the encounter's start (the stepper is not cloned: the prefix
//! is replayed), so the budget counts simulations as Monte Carlo's does.
//!
//! With [`crate::MctsSettings::ce_stage_share`] above 0 the search is staged: that share of the
//! budget runs the cross-entropy loop over the window's block distributions first (its own
//! simulations, counted), and the tree's seeds then draw each second's values from the fitted
//! `N(mean, sd)` of its block instead of the nominal `N(0, 1)` (the likelihood is still the
//! nominal one). The stage supplies the sustained, block-wise push a white-noise seed cannot
//! (docs/decisions/stress.md, "Targets").

use crate::ce::{self, Fitted};
use crate::flight::{FailureLog, Target};
use crate::{Method, SearchSettings, StressError, stream_seed};
use casx_sim::rng::splitmix64;
use casx_sim::{AdvisoryLogic, Disturbance, StepDisturbance};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

struct Node {
    visits: u64,
    /// (seed, child node, visits through it, mean return through it)
    children: Vec<Edge>,
}

struct Edge {
    seed: u64,
    node: usize,
    visits: u64,
    mean: f64,
}

pub(crate) fn run<L: AdvisoryLogic>(
    target: &Target<'_, L>,
    settings: &SearchSettings,
    log: &mut FailureLog,
) -> Result<u64, StressError> {
    let s = settings.mcts;
    let mut nodes = vec![Node {
        visits: 0,
        children: Vec::new(),
    }];
    // The spread of the returns seen (UCB's scale): Welford's running variance.
    let (mut count, mut mean, mut m2) = (0u64, 0.0f64, 0.0f64);
    let start = target.window_start;
    // With a prefix action, level 0 of the tree is the seconds before the window.
    let prefix = usize::from(s.prefix_action && start > 0);
    let depth_limit = s
        .max_depth
        .min((target.seconds - start).div_ceil(s.block_s) + prefix);
    let (block, hold) = (s.block_s, s.hold);
    let stage = (s.ce_stage_share * settings.budget as f64).floor() as u64;
    let fitted = if stage > 0 {
        Some(ce::fit(
            target,
            &settings.ce,
            settings.seed,
            Method::Mcts,
            stage,
            log,
        )?)
    } else {
        None
    };
    for i in stage + 1..=settings.budget {
        let mut rng =
            ChaCha8Rng::seed_from_u64(stream_seed(settings.seed, target.index, Method::Mcts, i));
        let scale = if count > 1 {
            (m2 / (count - 1) as f64).sqrt().max(1e-9)
        } else {
            1.0
        };
        // Selection and expansion: the path of (node, edge) pairs and the seeds along it.
        let mut path: Vec<(usize, usize)> = Vec::new();
        let mut seeds: Vec<u64> = Vec::new();
        let mut at = 0usize;
        while seeds.len() < depth_limit {
            let node = &nodes[at];
            let allowed =
                (s.widening_k * ((node.visits + 1) as f64).powf(s.widening_alpha)).ceil() as usize;
            if node.children.len() < allowed.max(1) {
                let seed = rng.next_u64();
                let child = nodes.len();
                nodes.push(Node {
                    visits: 0,
                    children: Vec::new(),
                });
                let edges = &mut nodes[at].children;
                edges.push(Edge {
                    seed,
                    node: child,
                    visits: 0,
                    mean: 0.0,
                });
                path.push((at, edges.len() - 1));
                seeds.push(seed);
                break;
            }
            let ln_n = (node.visits.max(1) as f64).ln();
            let best = node
                .children
                .iter()
                .enumerate()
                .map(|(e, edge)| {
                    let bonus = s.exploration * scale * (ln_n / edge.visits.max(1) as f64).sqrt();
                    (e, edge.mean + bonus)
                })
                // The first of equal scores: a function of the tree only.
                .fold(
                    (0, f64::NEG_INFINITY),
                    |acc, x| if x.1 > acc.1 { x } else { acc },
                )
                .0;
            let edge = &node.children[best];
            path.push((at, best));
            seeds.push(edge.seed);
            at = edge.node;
        }
        // Simulation: the tree's seeds, then the rollout's.
        let mut rollout_seed = 0;
        // The root's first child is the prefix at the mode; the others are seeded prefixes.
        let mode_prefix = prefix == 0 || path.first().map(|p| p.1) == Some(0);
        let flight = target.fly(|k| {
            if k < start {
                if mode_prefix {
                    return Disturbance::Explicit(StepDisturbance::ZERO);
                }
                let action = match seeds.first() {
                    Some(&seed) => seed,
                    None => {
                        if rollout_seed == 0 {
                            rollout_seed = rng.next_u64();
                        }
                        rollout_seed
                    }
                };
                return Disturbance::Seed(splitmix64(action ^ k as u64));
            }
            let k = k - start;
            let b = k / block + prefix;
            let action = if b < seeds.len() {
                seeds[b]
            } else {
                if k.is_multiple_of(block) || rollout_seed == 0 {
                    rollout_seed = rng.next_u64();
                }
                rollout_seed
            };
            let second = if hold {
                action
            } else {
                splitmix64(action ^ k as u64)
            };
            match &fitted {
                Some(f) => Disturbance::Explicit(around(f, target.used, k, second)),
                None => Disturbance::Seed(second),
            }
        })?;
        let g = flight.reward;
        // A flight that ended (NMAC) inside the tree's path backs up only the blocks it flew.
        let flown = flight.values.len().saturating_sub(start).div_ceil(block) + prefix;
        log.note(i, flight);
        for (depth, &(node, edge)) in path.iter().enumerate() {
            if depth >= flown {
                break;
            }
            nodes[node].visits += 1;
            let e = &mut nodes[node].children[edge];
            e.visits += 1;
            e.mean += (g - e.mean) / e.visits as f64;
        }
        count += 1;
        let delta = g - mean;
        mean += delta / count as f64;
        m2 += delta * (g - mean);
    }
    Ok(settings.budget)
}

/// Second `k` of the window drawn from the fitted distribution of its block, the standard
/// normals from `seed` (a value the simulator does not use stays 0).
fn around(fitted: &Fitted, used: [bool; 30], k: usize, seed: u64) -> StepDisturbance {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let b = (k / fitted.block_s).min(fitted.means.len() - 1);
    let (means, sds) = (&fitted.means[b], &fitted.sds[b]);
    let values: [f64; 30] = std::array::from_fn(|v| {
        if used[v] {
            let z: f64 = StandardNormal.sample(&mut rng);
            means[v] + sds[v] * z
        } else {
            0.0
        }
    });
    StepDisturbance::from_values(&values)
}
