//! The cross-entropy method over the disturbance distributions: each used value of each block of
//! `block_s` seconds is drawn from its own Gaussian `N(mean, sd)` (initially the nominal
//! `N(0, 1)`), the same for every second of the block; each iteration
//! flies a population, keeps the elite fraction by reward and refits every mean and sd to the
//! elites (smoothed, the sd floored). The flights are driven by explicit values, so each
//! failure's log-likelihood is still measured under the nominal `N(0, 1)` model.
//!
//! [`fit`] is the loop itself on a given share of the budget and stream tag, so that MCTS can
//! spend the first share of its own budget on it ([`crate::MctsSettings::ce_stage_share`]) and
//! grow its tree around the fitted distribution.

use crate::flight::{FailureLog, Target};
use crate::{CeSettings, Method, SearchSettings, StressError, stream_seed};
use casx_sim::{AdvisoryLogic, Disturbance, StepDisturbance};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

pub(crate) fn run<L: AdvisoryLogic>(
    target: &Target<'_, L>,
    settings: &SearchSettings,
    log: &mut FailureLog,
) -> Result<u64, StressError> {
    let fitted = fit(
        target,
        &settings.ce,
        settings.seed,
        Method::CrossEntropy,
        settings.budget,
        log,
    )?;
    Ok(fitted.spent)
}

/// The distribution the cross-entropy loop ends with: per block of `block_s` seconds of the
/// searched window, a mean and a standard deviation of each of the 30 values (unused values
/// keep `N(0, 1)`).
pub(crate) struct Fitted {
    /// Seconds a block covers.
    pub block_s: usize,
    /// Per block, each value's mean.
    pub means: Vec<[f64; 30]>,
    /// Per block, each value's standard deviation.
    pub sds: Vec<[f64; 30]>,
    /// Simulations flown.
    pub spent: u64,
}

/// Run the cross-entropy loop for `budget` simulations (iteration `i` on the stream of
/// (`seed`, encounter, `method`, `i`), 1-based), noting every flight in `log`.
pub(crate) fn fit<L: AdvisoryLogic>(
    target: &Target<'_, L>,
    c: &CeSettings,
    seed: u64,
    method: Method,
    budget: u64,
    log: &mut FailureLog,
) -> Result<Fitted, StressError> {
    let start = target.window_start;
    let seconds = target.seconds - start;
    let block = c.block_s;
    let n = seconds.div_ceil(block);
    let mut means = vec![[0.0f64; 30]; n];
    let mut sds = vec![[1.0f64; 30]; n];
    let mut spent = 0u64;
    while spent < budget {
        let population = c.population.min(budget - spent);
        let mut scored: Vec<(f64, u64, Vec<[f64; 30]>)> = Vec::with_capacity(population as usize);
        for _ in 0..population {
            spent += 1;
            let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(seed, target.index, method, spent));
            let mut held = [0.0; 30];
            let sample: Vec<[f64; 30]> = (0..seconds)
                .map(|k| {
                    if !c.hold || k.is_multiple_of(block) {
                        held = std::array::from_fn(|v| {
                            if target.used[v] {
                                let z: f64 = StandardNormal.sample(&mut rng);
                                means[k / block][v] + sds[k / block][v] * z
                            } else {
                                0.0
                            }
                        });
                    }
                    held
                })
                .collect();
            let flight = target.fly(|k| {
                Disturbance::Explicit(if k < start {
                    StepDisturbance::ZERO
                } else {
                    StepDisturbance::from_values(&sample[k - start])
                })
            })?;
            scored.push((flight.reward, spent, sample));
            log.note(spent, flight);
        }
        // Elites: the highest rewards (ties by simulation number).
        scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let elites = ((c.elite_fraction * population as f64).ceil() as usize)
            .clamp(2.min(scored.len()), scored.len());
        let elite = &scored[..elites];
        for b in 0..n {
            let span = b * block..((b + 1) * block).min(seconds);
            // Held values: one draw per block (its first second) is the sample.
            let span = if c.hold {
                span.start..span.start + 1
            } else {
                span
            };
            let m = (elite.len() * span.len()) as f64;
            for v in (0..30).filter(|&v| target.used[v]) {
                let values = || {
                    elite
                        .iter()
                        .flat_map(|e| e.2[span.clone()].iter().map(|s| s[v]))
                };
                let mu = values().sum::<f64>() / m;
                let var = values().map(|x| (x - mu).powi(2)).sum::<f64>() / m;
                let k = b;
                means[k][v] = c.smoothing * mu + (1.0 - c.smoothing) * means[k][v];
                let sd = c.smoothing * var.sqrt() + (1.0 - c.smoothing) * sds[k][v];
                sds[k][v] = sd.max(c.min_sd);
            }
        }
    }
    Ok(Fitted {
        block_s: block,
        means,
        sds,
        spent,
    })
}
