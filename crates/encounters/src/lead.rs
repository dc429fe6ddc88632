//! Lead time: the time from the start of an encounter to its time of closest approach (TCA).
//!
//! Every set takes it as the generator parameter `tca_s`. An evaluation set must begin outside
//! the alerting region of every logic under test, or the logic acts on a track one report old
//! and the first seconds of the encounter decide the result (see `docs/decisions/encounters.md`).

use crate::error::{EncounterError, Result};

/// The longest lead time any set accepts (s): ten minutes of straight flight before TCA is
/// already far outside every logic's alerting region, and longer only costs simulation time.
pub const MAX_TCA_S: usize = 600;

/// Every track goes on at least this long after TCA (s), so that the closest approach and the
/// first seconds of separation after it are inside the flight.
pub const MIN_POST_TCA_S: usize = 10;

// The defaults are the shortest of 150, 200, 250 and 300 s at which, with the study's quick
// tables, no logic alerts within 5 s of the first report in more than 0.2% of its alerted
// encounters, half the study's 1% limit or less (docs/decisions/encounters.md has the sweep).

/// Default lead time of the LLCEM sets (`llcem`, `llcem-close`) (s): the model's own 50 s window
/// (TCA 40 s into it) preceded by a 210 s extension.
pub const LLCEM_DEFAULT_TCA_S: usize = 250;
/// Default lead time of the OpSuit set (s): its rotorcraft ownships are slow, so the encounters
/// close slowly and need the longest lead.
pub const OPSUIT_DEFAULT_TCA_S: usize = 300;
/// Default lead time of the Hovering set (s).
pub const HOVERING_DEFAULT_TCA_S: usize = 250;

/// Checks a lead time given as a number of seconds: a whole number in `min..=MAX_TCA_S`.
/// `min_reason` says where the lower bound comes from (it goes into the error message).
///
/// # Errors
/// [`EncounterError::InvalidParameter`] naming `tca_s` and the allowed range.
pub fn check_tca_s(value: f64, min: usize, min_reason: &str) -> Result<usize> {
    let whole = value.is_finite() && value.fract() == 0.0;
    if !whole || value < min as f64 || value > MAX_TCA_S as f64 {
        return Err(EncounterError::InvalidParameter {
            name: "tca_s".into(),
            value: format!("{value}"),
            expected: format!("a whole number of seconds from {min} ({min_reason}) to {MAX_TCA_S}"),
        });
    }
    Ok(value as usize)
}

/// Parses and checks a lead time given as text (see [`check_tca_s`]).
///
/// # Errors
/// [`EncounterError::InvalidParameter`] naming `tca_s` and the allowed range.
pub fn parse_tca_s(text: &str, min: usize, min_reason: &str) -> Result<usize> {
    let value: f64 = text
        .trim()
        .parse()
        .map_err(|_| EncounterError::InvalidParameter {
            name: "tca_s".into(),
            value: text.to_string(),
            expected: format!("a whole number of seconds from {min} ({min_reason}) to {MAX_TCA_S}"),
        })?;
    check_tca_s(value, min, min_reason)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn out_of_range_lead_times_are_refused_naming_the_range() {
        for bad in ["-5", "0", "39", "12.5", "601", "1e9", "nan", "soon"] {
            let err = parse_tca_s(bad, 40, "the model's window")
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("`tca_s`") && err.contains("from 40 (the model's window) to 600"),
                "{bad}: {err}"
            );
        }
        assert_eq!(parse_tca_s(" 150 ", 40, "x").unwrap(), 150);
        assert_eq!(parse_tca_s("40", 40, "x").unwrap(), 40);
        assert_eq!(parse_tca_s("600", 40, "x").unwrap(), 600);
    }
}
