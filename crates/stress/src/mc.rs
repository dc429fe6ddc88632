//! Direct Monte Carlo: each simulation a fresh sequence of per-second seeds (the baseline).

use crate::flight::{FailureLog, Target};
use crate::{Method, SearchSettings, StressError, stream_seed};
use casx_sim::{AdvisoryLogic, Disturbance};
use rand::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub(crate) fn run<L: AdvisoryLogic>(
    target: &Target<'_, L>,
    settings: &SearchSettings,
    log: &mut FailureLog,
) -> Result<u64, StressError> {
    for i in 1..=settings.budget {
        let mut rng = ChaCha8Rng::seed_from_u64(stream_seed(
            settings.seed,
            target.index,
            Method::MonteCarlo,
            i,
        ));
        let flight = target.fly(|_| Disturbance::Seed(rng.next_u64()))?;
        log.note(i, flight);
    }
    Ok(settings.budget)
}
