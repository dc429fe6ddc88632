//! The alerting profile (the paper's "top view policy plot"): where around the ownship each logic
//! alerts against a co-altitude intruder, with surveillance noise and an unresponsive ownship.
//!
//! The ownship flies straight and level at [`OWN_SPEED_FPS`]; because it is unresponsive its
//! path does not depend on the advisories, so the profile is the logics' response to the
//! geometry alone. For every cell of the cross-track / along-track plane and every intruder
//! heading in [`HEADINGS`] steps, the intruder (co-altitude, level, [`INTRUDER_SPEED_FPS`]) sits
//! at the cell's centre; the belief is [`BELIEF_SAMPLES`] noisy surveillance draws of both
//! aircraft (ownship NACp 10, intruder NACp 9, velocity noise of the study's model) and each
//! logic is asked for its first advisory (previous advisory COC). A cell is marked for a logic
//! when the logic alerts for at least one heading: the extent of its alerting region.

use std::fmt::Write as _;

use casx_dynamics::AircraftState;
use casx_metrics::report::{ALERT_H, ALERT_S, ALERT_V, AlertingProfile, alert_category};
use casx_sim::surveillance::{Nacp, SurveillanceModel};
use casx_sim::tracker::Kinematics;
use casx_sim::{AdvisoryLogic, Dimension};
use rayon::prelude::*;

use super::{Layout, write_atomic};

/// Ownship ground speed (ft/s, about 89 kt: inside every logic's speed grid).
pub const OWN_SPEED_FPS: f64 = 150.0;
/// Intruder ground speed (ft/s).
pub const INTRUDER_SPEED_FPS: f64 = 150.0;
/// Number of intruder headings tried per cell (evenly spaced over 360 deg).
pub const HEADINGS: usize = 24;
/// Belief samples per query.
pub const BELIEF_SAMPLES: usize = 5;
/// Cross-track extent (NM, symmetric).
pub const CROSS_TRACK_NM: f64 = 8.0;
/// Along-track extent (NM): behind, ahead.
pub const ALONG_TRACK_NM: (f64, f64) = (-8.0, 12.0);

const FT_PER_NM: f64 = 6076.1155;

fn centers(lo: f64, hi: f64, cell: f64) -> Vec<f64> {
    let n = ((hi - lo) / cell).round().max(1.0) as usize;
    (0..n).map(|i| lo + (i as f64 + 0.5) * cell).collect()
}

/// Computes the profile of logics of distinct dimensions (the spec's `profile`); a cell's
/// category names the dimensions that alert there.
pub fn alerting_profile<L: AdvisoryLogic>(
    logics: &[(Dimension, L)],
    cell_nm: f64,
    seed: u64,
) -> crate::Result<AlertingProfile> {
    let cross = centers(-CROSS_TRACK_NM, CROSS_TRACK_NM, cell_nm);
    let along = centers(ALONG_TRACK_NM.0, ALONG_TRACK_NM.1, cell_nm);
    let bit_of = |d: Dimension| match d {
        Dimension::Speed => ALERT_S,
        Dimension::Horizontal => ALERT_H,
        Dimension::Vertical => ALERT_V,
    };
    let surveillance = SurveillanceModel::default();
    let nx = cross.len();
    let cells: Vec<crate::Result<u8>> = (0..nx * along.len())
        .into_par_iter()
        .map(|cell| {
            let (ix, iy) = (cell % nx, cell / nx);
            // Ownship at the origin heading north (+y): along-track is +y, cross-track +x (right).
            let own = AircraftState {
                ground_speed_fps: OWN_SPEED_FPS,
                heading_rad: std::f64::consts::FRAC_PI_2,
                h_ft: 5000.0,
                ..AircraftState::default()
            };
            let mut mask = 0u8;
            let mut rng = casx_sim::rng::stream_rng(
                seed,
                cell as u64,
                casx_sim::rng::StreamTag::OwnSurveillance,
            );
            for k in 0..HEADINGS {
                let heading = std::f64::consts::FRAC_PI_2
                    + k as f64 * std::f64::consts::TAU / HEADINGS as f64;
                let intruder = AircraftState {
                    x_ft: cross[ix] * FT_PER_NM,
                    y_ft: along[iy] * FT_PER_NM,
                    h_ft: 5000.0,
                    ground_speed_fps: INTRUDER_SPEED_FPS,
                    heading_rad: casx_dynamics::wrap_angle_rad(heading),
                    vertical_rate_fps: 0.0,
                };
                let belief: Vec<(f64, casx_sim::RelativeState)> = (0..BELIEF_SAMPLES)
                    .map(|_| {
                        let o = surveillance.measure(&own, Nacp::Nacp10, 0.0, &mut rng);
                        let i = surveillance.measure(&intruder, Nacp::Nacp9, 0.0, &mut rng);
                        let kin = |m: casx_sim::surveillance::Measurement| Kinematics {
                            x_ft: m.x_ft,
                            y_ft: m.y_ft,
                            h_ft: m.h_ft,
                            vx_fps: m.vx_fps,
                            vy_fps: m.vy_fps,
                            vh_fps: m.vh_fps,
                        };
                        let rel = casx_sim::relative::relative_state(
                            &kin(o),
                            &kin(i),
                            own.heading_rad,
                            intruder.heading_rad,
                        );
                        (1.0 / BELIEF_SAMPLES as f64, rel)
                    })
                    .collect();
                for (dimension, table) in logics {
                    let bit = bit_of(*dimension);
                    if mask & bit == 0
                        && table.advise(&belief, 0, casx_sim::logic::ALL_ACTIONS)? != 0
                    {
                        mask |= bit;
                    }
                }
            }
            Ok(mask)
        })
        .collect();
    let cells = cells.into_iter().collect::<crate::Result<Vec<u8>>>()?;
    Ok(AlertingProfile {
        cross_track_nm: cross,
        along_track_nm: along,
        cells,
    })
}

/// Writes `alerting_profile.csv`: one row per cell.
pub fn write_profile(layout: &Layout, profile: &AlertingProfile) -> crate::Result<()> {
    let mut text = String::from("cross_track_nm,along_track_nm,alerting\n");
    let nx = profile.cross_track_nm.len();
    for (cell, mask) in profile.cells.iter().enumerate() {
        let _ = writeln!(
            text,
            "{},{},{}",
            profile.cross_track_nm[cell % nx],
            profile.along_track_nm[cell / nx],
            alert_category(*mask).unwrap_or("?")
        );
    }
    write_atomic(&layout.file("alerting_profile.csv"), text.as_bytes())
}
