//! One flown encounter as the metrics crate's [`EncounterTrace`] (the figure of `casx trace`):
//! the simulator's second-by-second trace, the nominal tracks, each equipped aircraft's advisory
//! timelines and the outcome table.

use casx_dynamics::{AircraftState, Performance, integrate};
use casx_encounters::{Encounter, EncounterTrack};
use casx_metrics::report::{
    AdvisoryTimeline, EncounterTrace, TracePosition, TraceSecond, encounter_page,
};
use casx_sim::{
    AdvisoryLogic, Dimension, EncounterRecord, EncounterRun, Equipage, LogicSelection, LogicSet,
    SimConfig, TableLogic, TraceStep,
};

use crate::error::StudyError;

/// The time an encounter figure draws (`auto`, `full` or `T0,T1` in seconds).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TraceWindow {
    /// Around what happened ([`EncounterTrace::auto_window`]).
    Auto,
    /// The whole flight.
    Full,
    /// From the first time to the second (s).
    Between(f64, f64),
}

impl std::str::FromStr for TraceWindow {
    type Err = StudyError;

    fn from_str(text: &str) -> Result<Self, StudyError> {
        match text.trim() {
            "auto" => Ok(TraceWindow::Auto),
            "full" => Ok(TraceWindow::Full),
            other => {
                let parsed = other.split_once(',').and_then(|(a, b)| {
                    Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?))
                });
                match parsed {
                    Some((a, b)) if a.is_finite() && b.is_finite() && a < b => {
                        Ok(TraceWindow::Between(a, b))
                    }
                    _ => Err(StudyError::Window {
                        text: text.to_owned(),
                    }),
                }
            }
        }
    }
}

/// One flown encounter drawn: the figure and its HTML page (the figure and the outcome table).
#[derive(Debug, Clone)]
pub struct EncounterDrawing {
    /// The figure's SVG markup.
    pub svg: String,
    /// The page.
    pub html: String,
}

/// Draws a traced flight ([`encounter_trace`]) over `window`.
///
/// # Errors
/// A figure the metrics crate cannot draw.
pub fn draw_encounter<L: AdvisoryLogic>(
    flown: &FlownEncounter<'_, L>,
    steps: &[TraceStep],
    run: &EncounterRun,
    window: TraceWindow,
) -> Result<EncounterDrawing, StudyError> {
    let mut trace = encounter_trace(flown, steps, run);
    trace.window_s = match window {
        TraceWindow::Auto => Some(trace.auto_window()),
        TraceWindow::Full => None,
        TraceWindow::Between(a, b) => Some((a, b)),
    };
    let (svg, html) = encounter_page(&trace)?;
    Ok(EncounterDrawing {
        svg: svg.markup,
        html,
    })
}

/// Flies `flown` with its trace (the flight `casx simulate --seed` flies, bit for bit) and draws
/// it over `window`; returns the flight and the drawing (`casx trace`).
///
/// # Errors
/// A simulator error; a figure the metrics crate cannot draw.
pub fn trace_encounter<L: AdvisoryLogic>(
    flown: &FlownEncounter<'_, L>,
    window: TraceWindow,
) -> Result<(EncounterRun, EncounterDrawing), StudyError> {
    let mut steps = Vec::new();
    let run = casx_sim::simulate_encounter_traced(
        flown.encounter,
        flown.index,
        Equipage {
            own: flown.own.1,
            intruder: flown.intruder.1,
        },
        flown.config,
        flown.seed,
        Some(&mut steps),
    )?;
    let drawing = draw_encounter(flown, &steps, &run, window)?;
    Ok((run, drawing))
}

/// What was flown: the encounter, its place in its set, both aircraft's logics, the settings and
/// the seed. Generic over the logic (the study flies [`crate::FlownLogic`]s, `casx trace` tables).
pub struct FlownEncounter<'a, L = TableLogic> {
    /// The encounter.
    pub encounter: &'a Encounter,
    /// Its index in the set.
    pub index: u64,
    /// The set's name (the figure's title).
    pub set: &'a str,
    /// The ownship's logics.
    pub own: (LogicSelection, &'a LogicSet<&'a L>),
    /// The intruder's logics (none: unequipped).
    pub intruder: (LogicSelection, &'a LogicSet<&'a L>),
    /// The simulation settings.
    pub config: &'a SimConfig,
    /// The master seed.
    pub seed: u64,
}

/// The figure's data for a flight traced by `casx_sim::simulate_encounter_traced`; the window is
/// left to the caller (`None`: the whole flight).
pub fn encounter_trace<L: AdvisoryLogic>(
    flown: &FlownEncounter<'_, L>,
    steps: &[TraceStep],
    run: &EncounterRun,
) -> EncounterTrace {
    let (own_sel, own_set) = flown.own;
    let (int_sel, int_set) = flown.intruder;
    EncounterTrace {
        encounter: format!("{} (id {})", flown.index, flown.encounter.id),
        set: flown.set.to_string(),
        own_logics: own_sel.to_string(),
        intruder_logics: if int_sel.any() {
            int_sel.to_string()
        } else {
            "unequipped".into()
        },
        seconds: seconds_of(flown.encounter, steps, flown.config),
        timelines: timelines(steps, own_set, int_set),
        cpa_s: run.separation.at_cpa.t_s,
        nmac_s: run.separation.nmac_time_s,
        window_s: None,
        outcome: outcome_rows(&run.record, flown.seed),
    }
}

fn position(s: &AircraftState) -> TracePosition {
    TracePosition {
        x_ft: s.x_ft,
        y_ft: s.y_ft,
        h_ft: s.h_ft,
    }
}

/// A track's nominal states at `t = 0 .. n - 1` (its commands flown without CAS).
fn nominal_states(track: &EncounterTrack, perf: &Performance, n: usize) -> Vec<AircraftState> {
    let mut state = track.initial;
    let mut out = Vec::with_capacity(n);
    for command in track.commands.iter().take(n) {
        out.push(state);
        state = integrate(&state, &perf.nominal_command(command), 1.0);
    }
    out
}

/// The trace's seconds: the recorded flight, or (neither aircraft equipped, nothing recorded)
/// the nominal flight of both.
fn seconds_of(encounter: &Encounter, steps: &[TraceStep], config: &SimConfig) -> Vec<TraceSecond> {
    let n = encounter
        .own
        .commands
        .len()
        .min(encounter.intruder.commands.len());
    let own_perf = config
        .own_performance
        .unwrap_or_else(|| Performance::for_kind(encounter.own.kind));
    let int_perf = config
        .intruder_performance
        .unwrap_or_else(|| Performance::for_kind(encounter.intruder.kind));
    let own_nominal = nominal_states(&encounter.own, &own_perf, n);
    let int_nominal = nominal_states(&encounter.intruder, &int_perf, n);
    (0..n)
        .map(|k| {
            let (own, intruder) = steps
                .get(k)
                .map_or((own_nominal[k], int_nominal[k]), |s| (s.own, s.intruder));
            TraceSecond {
                t_s: k as f64,
                own: position(&own),
                intruder: position(&intruder),
                own_nominal: position(&steps.get(k).map_or(own_nominal[k], |s| s.own_nominal)),
                intruder_nominal: position(&int_nominal[k]),
            }
        })
        .collect()
}

/// One timeline row per dimension of each equipped aircraft.
fn timelines<L: AdvisoryLogic>(
    steps: &[TraceStep],
    own: &LogicSet<&L>,
    intruder: &LogicSet<&L>,
) -> Vec<AdvisoryTimeline> {
    let mut rows = Vec::new();
    for (aircraft, set) in [("own", own), ("intruder", intruder)] {
        for d in Dimension::ALL {
            let Some(logic) = set.get(d) else { continue };
            let clear = logic.advisories()[0].name.clone();
            let advisories = steps
                .iter()
                .map(|s| {
                    let names = if aircraft == "own" {
                        &s.own_advisories
                    } else {
                        &s.intruder_advisories
                    };
                    names[d.slot()].clone().unwrap_or_else(|| clear.clone())
                })
                .collect();
            rows.push(AdvisoryTimeline {
                aircraft: aircraft.into(),
                dimension: d.name().into(),
                clear,
                advisories,
            });
        }
    }
    rows
}

/// The outcome table of the page.
fn outcome_rows(record: &EncounterRecord, seed: u64) -> Vec<(String, String)> {
    let yes = |b: bool| if b { "yes" } else { "no" }.to_string();
    let seconds = |t: Option<f64>| t.map_or("none".into(), |t| format!("{t:.1}"));
    vec![
        ("index in the set".into(), record.index.to_string()),
        ("encounter id".into(), record.id.to_string()),
        ("weight".into(), format!("{}", record.weight)),
        ("seed".into(), seed.to_string()),
        ("NMAC".into(), yes(record.nmac)),
        ("NMAC without CAS".into(), yes(record.nmac_nominal)),
        ("P(NMAC)".into(), format!("{:.6}", record.p_nmac)),
        (
            "P(NMAC) without CAS".into(),
            format!("{:.6}", record.p_nmac_nominal),
        ),
        ("HMD at TCA (ft)".into(), format!("{:.1}", record.hmd_ft)),
        ("VMD at TCA (ft)".into(), format!("{:.1}", record.vmd_ft)),
        ("TCA (s)".into(), format!("{:.2}", record.tca_s)),
        ("CPA (s)".into(), format!("{:.2}", record.cpa_s)),
        (
            "minimum horizontal separation (ft)".into(),
            format!("{:.1}", record.min_hsep_ft),
        ),
        (
            "minimum vertical separation (ft)".into(),
            format!("{:.1}", record.min_vsep_ft),
        ),
        ("ownship alerted".into(), yes(record.alerted)),
        ("first alert (s)".into(), seconds(record.first_alert_s)),
        (
            "alert lead before the nominal CPA (s)".into(),
            seconds(record.alert_lead_s),
        ),
        (
            "advisory changes".into(),
            record.advisory_changes.to_string(),
        ),
        ("reversals".into(), record.reversals.to_string()),
        ("strengthenings".into(), record.strengthenings.to_string()),
        ("intruder alerted".into(), yes(record.intruder_alerted)),
        (
            "largest cross-track deviation (ft)".into(),
            format!("{:.1}", record.cross_track_dev_ft),
        ),
        (
            "largest vertical deviation (ft)".into(),
            format!("{:.1}", record.vertical_dev_ft),
        ),
        ("intruder NACp".into(), record.intruder_nacp.to_string()),
    ]
}

#[cfg(test)]
mod tests {
    use super::TraceWindow;

    #[test]
    fn a_window_is_auto_full_or_an_increasing_pair_of_times() {
        assert_eq!("auto".parse::<TraceWindow>().unwrap(), TraceWindow::Auto);
        assert_eq!(" full ".parse::<TraceWindow>().unwrap(), TraceWindow::Full);
        assert_eq!(
            "10, 30.5".parse::<TraceWindow>().unwrap(),
            TraceWindow::Between(10.0, 30.5)
        );
        for bad in ["", "5,1", "5,5", "1", "a,b", "0,inf", "1,2,3"] {
            let err = bad.parse::<TraceWindow>().unwrap_err().to_string();
            assert!(
                err.starts_with(&format!("`{bad}`: expected auto")),
                "{bad}: {err}"
            );
        }
    }
}
