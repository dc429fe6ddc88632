//! The cross-entropy method over the disturbance distributions: each used value of each second
//! is drawn from its own Gaussian `N(mean, sd)` (initially the nominal `N(0, 1)`); each iteration
//! flies a population, keeps the elite fraction by reward and refits every mean and sd to the
//! elites (smoothed, the sd floored). The flights are driven by explicit values, so each
//! failure's log-likelihood is still measured under the nominal `N(0, 1)` model.

use crate::flight::{FailureLog, Target};
use crate::{Method, SearchSettings, StressError, stream_seed};
use casx_sim::{AdvisoryLogic, Disturbance, StepDisturbance};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

pub(crate) fn run<L: AdvisoryLogic>(
    target: &Target<'_, L>,
    settings: &SearchSettings,
    log: &mut FailureLog,
) -> Result<u64, StressError> {
    let c = settings.ce;
    let n = target.seconds;
    let mut means = vec![[0.0f64; 30]; n];
    let mut sds = vec![[1.0f64; 30]; n];
    let mut spent = 0u64;
    while spent < settings.budget {
        let population = c.population.min(settings.budget - spent);
        let mut scored: Vec<(f64, u64, Vec<[f64; 30]>)> = Vec::with_capacity(population as usize);
        for _ in 0..population {
            spent += 1;
            let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(
                settings.seed,
                target.index,
                Method::CrossEntropy,
                spent,
            ));
            let sample: Vec<[f64; 30]> = (0..n)
                .map(|k| {
                    std::array::from_fn(|v| {
                        if target.used[v] {
                            let z: f64 = StandardNormal.sample(&mut rng);
                            means[k][v] + sds[k][v] * z
                        } else {
                            0.0
                        }
                    })
                })
                .collect();
            let flight =
                target.fly(|k| Disturbance::Explicit(StepDisturbance::from_values(&sample[k])))?;
            scored.push((flight.reward, spent, sample));
            log.note(spent, flight);
        }
        // Elites: the highest rewards (ties by simulation number).
        scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let elites = ((c.elite_fraction * population as f64).ceil() as usize)
            .clamp(2.min(scored.len()), scored.len());
        let elite = &scored[..elites];
        let m = elite.len() as f64;
        for k in 0..n {
            for v in (0..30).filter(|&v| target.used[v]) {
                let mu = elite.iter().map(|e| e.2[k][v]).sum::<f64>() / m;
                let var = elite.iter().map(|e| (e.2[k][v] - mu).powi(2)).sum::<f64>() / m;
                means[k][v] = c.smoothing * mu + (1.0 - c.smoothing) * means[k][v];
                let sd = c.smoothing * var.sqrt() + (1.0 - c.smoothing) * sds[k][v];
                sds[k][v] = sd.max(c.min_sd);
            }
        }
    }
    Ok(spent)
}
