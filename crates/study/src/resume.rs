//! Resume trusts nothing it did not write whole (issue 23): a run file is reused only when its
//! seal checks ([`casx_sweep::sealed`]); otherwise the local study flies it again and a step that
//! cannot (a Slurm job's input) refuses it by name.

use std::path::Path;

use casx_sim::EncounterRecord;

use crate::{Missing, StudyObserver};

/// The records of the existing run file at `path` when it can be reused; `None` when the local
/// study must fly it again (the reason is reported to `observer`); an error naming the file when
/// it cannot be reused and `missing` says the step cannot remake it.
pub(crate) fn reusable_run(
    path: &Path,
    what: &str,
    missing: Missing,
    observer: &dyn StudyObserver,
) -> crate::Result<Option<Vec<EncounterRecord>>> {
    match casx_sweep::sealed::check(path) {
        Ok(()) => {
            observer.reused(what);
            Ok(Some(casx_sim::read_records(path)?))
        }
        Err(reason) => {
            if missing == Missing::Refuse {
                casx_sweep::sealed::require(path)?;
            }
            // A run file of an older casx lacks the per-dimension advisory columns (and a seal).
            let reason = match casx_sim::read_records(path) {
                Err(casx_sim::SimError::OldRecordLayout { .. }) => "has the older layout".into(),
                _ => reason,
            };
            observer.step(&format!(
                "{what}: {} {reason}: flying it again",
                path.display()
            ));
            Ok(None)
        }
    }
}
