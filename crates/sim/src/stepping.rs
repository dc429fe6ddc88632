//! The stepping simulator: one encounter driven a second at a time by a [`Disturbance`] per
//! second (the black-box interface of adaptive stress testing: reset, step, log-likelihood of the
//! step, event, miss distance, terminal).
//!
//! [`crate::simulate_encounter`] is this simulator stepped with [`Disturbance::Nominal`] to the
//! end, so a search's nominal sequence is `casx simulate`'s run of the encounter, bit for bit.

use crate::altimetry::{self, layer_for_altitude};
use crate::closed_loop::{
    AltimetryMode, DimensionState, EncounterRun, Equipage, Leaders, SimConfig, System, TraceStep,
    check_encounter, deviation, duration, fly_nominal_pair, fly_second, p_nmac_of, sample_of,
};
use crate::disturbance::{Disturbance, DisturbanceModel, StepDisturbance, log_standard_normal};
use crate::error::SimError;
use crate::logic::AdvisoryLogic;
use crate::outcome::EncounterRecord;
use crate::rng::{StreamTag, stream_rng};
use crate::separation::{SeparationMonitor, SeparationSummary};
use crate::surveillance::{Nacp, draw_noise};
use casx_dynamics::{AircraftState, Performance, Pilot};
use casx_encounters::Encounter;
use std::sync::Arc;

/// What one second of a stepped encounter did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The end of the second flown (s since the encounter's start).
    pub t_s: f64,
    /// The log-likelihood of the second's disturbance under the models: the sum of the
    /// standard-normal log densities of the values it used (see [`crate::disturbance`]). Each
    /// value is a standard-normal draw scaled by its model's standard deviation, so this is also
    /// the log density of the noise itself up to a constant per value.
    pub log_likelihood: f64,
    /// The values the second used (unused ones 0): recording them and replaying them with
    /// [`Disturbance::Explicit`] flies the same second.
    pub disturbance: StepDisturbance,
    /// Whether an NMAC (500 ft / 100 ft at one instant) has occurred so far.
    pub nmac: bool,
    /// The miss distance so far: the smallest `max(hsep / 500 ft, |dh| / 100 ft)` over the
    /// instants examined (0 once an NMAC occurred), below 1 only inside the NMAC cylinder.
    pub miss_distance: f64,
    /// The smallest horizontal separation so far (ft).
    pub min_hsep_ft: f64,
    /// The smallest vertical separation so far (ft).
    pub min_vsep_ft: f64,
    /// Whether the encounter has ended (no second is left to fly).
    pub done: bool,
}

/// One encounter in flight, with the logics in the loop, stepped a second at a time.
pub struct EncounterStepper<'a, L> {
    encounter: &'a Encounter,
    index: u64,
    config: &'a SimConfig,
    model: DisturbanceModel,
    own_perf: Performance,
    int_perf: Performance,
    nominal: SeparationSummary,
    /// The ownship's nominal path, shared by the copies of the flight (a copy a second is made
    /// by [`crate::agent::AgentStepper`]; copying the path each time cost O(seconds)).
    own_nominal: Arc<[AircraftState]>,
    intruder_nacp: Nacp,
    own_system: Option<System<'a, L>>,
    int_system: Option<System<'a, L>>,
    own: AircraftState,
    intruder: AircraftState,
    monitor: SeparationMonitor,
    leaders: Leaders,
    deviations: (f64, f64, f64),
    second: usize,
    seconds: usize,
    log_likelihood: f64,
    trace: Option<Vec<TraceStep>>,
}

/// A copy of the flight in its current state (its random streams included): stepping the copy
/// flies what stepping the original would, so a caller can look one second ahead
/// ([`crate::agent::AgentStepper`] does, to show an agent the state its next decision sees).
impl<L> Clone for EncounterStepper<'_, L> {
    fn clone(&self) -> Self {
        Self {
            encounter: self.encounter,
            index: self.index,
            config: self.config,
            model: self.model,
            own_perf: self.own_perf,
            int_perf: self.int_perf,
            nominal: self.nominal,
            own_nominal: Arc::clone(&self.own_nominal),
            intruder_nacp: self.intruder_nacp,
            own_system: self.own_system.clone(),
            int_system: self.int_system.clone(),
            own: self.own,
            intruder: self.intruder,
            monitor: self.monitor.clone(),
            leaders: self.leaders,
            deviations: self.deviations,
            second: self.second,
            seconds: self.seconds,
            log_likelihood: self.log_likelihood,
            trace: self.trace.clone(),
        }
    }

    /// In place ([`crate::agent::AgentStepper`]'s copy a second): no temporary of the whole
    /// flight, the systems' buffers kept.
    fn clone_from(&mut self, source: &Self) {
        // Every field by name: a field added to the struct and not copied here fails to compile.
        let Self {
            encounter,
            index,
            config,
            model,
            own_perf,
            int_perf,
            nominal,
            own_nominal,
            intruder_nacp,
            own_system,
            int_system,
            own,
            intruder,
            monitor,
            leaders,
            deviations,
            second,
            seconds,
            log_likelihood,
            trace,
        } = source;
        self.encounter = *encounter;
        self.index = *index;
        self.config = *config;
        self.model = *model;
        self.own_perf = *own_perf;
        self.int_perf = *int_perf;
        self.nominal = *nominal;
        self.own_nominal.clone_from(own_nominal);
        self.intruder_nacp = *intruder_nacp;
        self.own_system.clone_from(own_system);
        self.int_system.clone_from(int_system);
        self.own = *own;
        self.intruder = *intruder;
        self.monitor.clone_from(monitor);
        self.leaders = *leaders;
        self.deviations = *deviations;
        self.second = *second;
        self.seconds = *seconds;
        self.log_likelihood = *log_likelihood;
        self.trace.clone_from(trace);
    }
}

impl<'a, L: AdvisoryLogic> EncounterStepper<'a, L> {
    /// The encounter at its start under master seed `seed` (the per-encounter draws: intruder
    /// NACp, altimetry biases, the pilots' non-response, from the encounter's streams as
    /// `casx simulate` makes them); `index` is its position in its set. The command
    /// perturbations follow [`DisturbanceModel::default`] (see [`Self::with_model`]).
    ///
    /// # Errors
    /// [`SimError::BadEncounter`] when the encounter has non-finite values or a negative weight.
    pub fn reset(
        encounter: &'a Encounter,
        index: u64,
        equipage: Equipage<'a, L>,
        config: &'a SimConfig,
        seed: u64,
    ) -> Result<Self, SimError> {
        check_encounter(encounter)?;
        let own_perf = config
            .own_performance
            .unwrap_or_else(|| Performance::for_kind(encounter.own.kind));
        let int_perf = config
            .intruder_performance
            .unwrap_or_else(|| Performance::for_kind(encounter.intruder.kind));
        let (nominal, own_nominal) =
            fly_nominal_pair(encounter, (&own_perf, &int_perf), config.chord_tolerance_ft);
        let own_equipped = equipage.own.selection().any();
        let int_equipped = equipage.intruder.selection().any();
        let id = encounter.id;

        let mut nacp_rng = stream_rng(seed, id, StreamTag::IntruderNacp);
        let intruder_nacp = config.surveillance.draw_intruder_nacp(&mut nacp_rng);
        let own_nacp = config.surveillance.own_nacp;
        let (own_bias, int_bias) = if config.altimetry == AltimetryMode::Sampled {
            let mut rng = stream_rng(seed, id, StreamTag::Altimetry);
            let own_layer = layer_for_altitude(encounter.own.initial.h_ft);
            let int_layer = layer_for_altitude(encounter.intruder.initial.h_ft);
            (
                altimetry::sample_bias(&mut rng, own_layer, own_equipped),
                altimetry::sample_bias(&mut rng, int_layer, int_equipped),
            )
        } else {
            (0.0, 0.0)
        };
        let make_system =
            |logics, me_nacp, other_nacp, me_bias, other_bias, tags: [StreamTag; 3]| {
                let mut pilot_rng = stream_rng(seed, id, tags[2]);
                let pilot = Pilot::new(config.pilot, &mut pilot_rng);
                System {
                    logics,
                    self_nacp: me_nacp,
                    other_nacp,
                    self_bias_ft: me_bias,
                    other_bias_ft: other_bias,
                    tracks: None,
                    reports: 0,
                    dims: [DimensionState {
                        current: 0,
                        issued_at_s: 0.0,
                        alert_began_s: 0.0,
                        clear_since_s: None,
                    }; 3],
                    pilot,
                    surveillance_rng: stream_rng(seed, id, tags[0]),
                    belief_rng: stream_rng(seed, id, tags[1]),
                    pilot_rng,
                    stats: Default::default(),
                    belief: Vec::with_capacity(config.belief_samples),
                }
            };
        let own_system = own_equipped.then(|| {
            make_system(
                equipage.own,
                own_nacp,
                intruder_nacp,
                own_bias,
                int_bias,
                [
                    StreamTag::OwnSurveillance,
                    StreamTag::OwnBelief,
                    StreamTag::OwnPilot,
                ],
            )
        });
        let int_system = int_equipped.then(|| {
            make_system(
                equipage.intruder,
                intruder_nacp,
                own_nacp,
                int_bias,
                own_bias,
                [
                    StreamTag::IntruderSurveillance,
                    StreamTag::IntruderBelief,
                    StreamTag::IntruderPilot,
                ],
            )
        });
        let (own, intruder) = (encounter.own.initial, encounter.intruder.initial);
        let mut monitor = SeparationMonitor::new();
        monitor.push(sample_of(0.0, &own, &intruder));
        Ok(Self {
            encounter,
            index,
            config,
            model: DisturbanceModel::default(),
            own_perf,
            int_perf,
            nominal,
            own_nominal: own_nominal.into(),
            intruder_nacp,
            own_system,
            int_system,
            own,
            intruder,
            monitor,
            leaders: [None; 3],
            deviations: (0.0, 0.0, 0.0),
            second: 0,
            seconds: duration(encounter),
            log_likelihood: 0.0,
            trace: None,
        })
    }

    /// The command perturbations' spread ([`DisturbanceModel::SURVEILLANCE_ONLY`]: none).
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] for a negative or non-finite standard deviation.
    pub fn with_model(mut self, model: DisturbanceModel) -> Result<Self, SimError> {
        model.validate()?;
        self.model = model;
        Ok(self)
    }

    /// Record a [`TraceStep`] every second from now on ([`Self::finish_traced`] returns them).
    pub fn record_trace(&mut self) {
        self.trace.get_or_insert_with(Vec::new);
    }

    /// Whether either aircraft has a logic.
    pub fn any_equipped(&self) -> bool {
        self.own_system.is_some() || self.int_system.is_some()
    }

    /// Whether every second has been flown.
    pub fn is_done(&self) -> bool {
        self.second >= self.seconds
    }

    /// Seconds flown so far.
    pub fn seconds_flown(&self) -> usize {
        self.second
    }

    /// Seconds in the encounter (the shorter of the two tracks).
    pub fn seconds_total(&self) -> usize {
        self.seconds
    }

    /// The sum of the log-likelihoods of the seconds flown so far.
    pub fn log_likelihood(&self) -> f64 {
        self.log_likelihood
    }

    /// The separation figures of the flight so far.
    pub fn separation(&self) -> SeparationSummary {
        self.monitor.summary()
    }

    /// The true states of the ownship and the intruder now.
    pub fn states(&self) -> (AircraftState, AircraftState) {
        (self.own, self.intruder)
    }

    /// The values a disturbance gives this second, unused ones set to 0.
    fn values_of(&mut self, disturbance: &Disturbance) -> Result<StepDisturbance, SimError> {
        let noisy = self.config.surveillance.noisy;
        let mut d = match disturbance {
            Disturbance::Nominal => {
                // The draws casx simulate makes, from each system's own surveillance stream.
                let mut d = StepDisturbance::ZERO;
                if noisy {
                    if let Some(sys) = self.own_system.as_mut() {
                        d.own_surveillance = [
                            draw_noise(&mut sys.surveillance_rng),
                            draw_noise(&mut sys.surveillance_rng),
                        ];
                    }
                    if let Some(sys) = self.int_system.as_mut() {
                        d.intruder_surveillance = [
                            draw_noise(&mut sys.surveillance_rng),
                            draw_noise(&mut sys.surveillance_rng),
                        ];
                    }
                }
                return Ok(d);
            }
            Disturbance::Seed(seed) => StepDisturbance::from_seed(*seed),
            Disturbance::Explicit(d) => {
                d.check_finite()?;
                *d
            }
        };
        if !noisy || self.own_system.is_none() {
            d.own_surveillance = [[0.0; 6]; 2];
        }
        if !noisy || self.int_system.is_none() {
            d.intruder_surveillance = [[0.0; 6]; 2];
        }
        for i in 0..3 {
            if !self.model.active(i) {
                d.own_command[i] = 0.0;
                d.intruder_command[i] = 0.0;
            }
        }
        Ok(d)
    }

    /// The log-likelihood of a second's values (unused ones are 0 and not counted).
    fn log_likelihood_of(&self, d: &StepDisturbance) -> f64 {
        let mut total = 0.0;
        let noisy = self.config.surveillance.noisy;
        if noisy && self.own_system.is_some() {
            total += d
                .own_surveillance
                .iter()
                .flatten()
                .copied()
                .map(log_standard_normal)
                .sum::<f64>();
        }
        if noisy && self.int_system.is_some() {
            total += d
                .intruder_surveillance
                .iter()
                .flatten()
                .copied()
                .map(log_standard_normal)
                .sum::<f64>();
        }
        for i in (0..3).filter(|&i| self.model.active(i)) {
            total +=
                log_standard_normal(d.own_command[i]) + log_standard_normal(d.intruder_command[i]);
        }
        total
    }

    /// Fly one second under `disturbance`: each equipped system measures (with the disturbance's
    /// surveillance draws), tracks and queries its logics, the pilots take in the advisories, and
    /// both aircraft fly their (perturbed) commands for a second.
    ///
    /// # Errors
    /// [`SimError::InvalidConfig`] when the encounter has ended or an explicit disturbance has a
    /// non-finite value; a logic's query error.
    pub fn step(&mut self, disturbance: &Disturbance) -> Result<StepOutcome, SimError> {
        if self.is_done() {
            return Err(SimError::InvalidConfig {
                field: "step",
                value: format!("second {} of {}", self.second, self.seconds),
                expected: "a step before the encounter's end (check `done`)",
            });
        }
        let d = self.values_of(disturbance)?;
        let log_likelihood = self.log_likelihood_of(&d);
        let (k, t) = (self.second, self.second as f64);
        let config = self.config;
        if let Some(sys) = self.own_system.as_mut() {
            sys.decide(
                0,
                t,
                &self.own,
                &self.intruder,
                config,
                &mut self.leaders,
                &d.own_surveillance,
            )?;
        }
        if let Some(sys) = self.int_system.as_mut() {
            sys.decide(
                1,
                t,
                &self.intruder,
                &self.own,
                config,
                &mut self.leaders,
                &d.intruder_surveillance,
            )?;
        }
        if let Some(trace) = self.trace.as_mut() {
            let names = |sys: &Option<System<'_, L>>| {
                sys.as_ref()
                    .map_or([None, None, None], System::advisory_names)
            };
            trace.push(TraceStep {
                t_s: t,
                own: self.own,
                intruder: self.intruder,
                own_nominal: self.own_nominal[k],
                own_advisories: names(&self.own_system),
                intruder_advisories: names(&self.int_system),
            });
        }
        let own_cmd = self
            .model
            .perturb(&self.encounter.own.commands[k], &d.own_command);
        let int_cmd = self
            .model
            .perturb(&self.encounter.intruder.commands[k], &d.intruder_command);
        let oc = match &self.own_system {
            Some(sys) => sys.pilot.command(&own_cmd, &self.own, &self.own_perf),
            None => self.own_perf.nominal_command(&own_cmd),
        };
        let ic = match &self.int_system {
            Some(sys) => sys.pilot.command(&int_cmd, &self.intruder, &self.int_perf),
            None => self.int_perf.nominal_command(&int_cmd),
        };
        fly_second(
            t,
            &mut self.own,
            &mut self.intruder,
            &oc,
            &ic,
            config.chord_tolerance_ft,
            &mut self.monitor,
        );
        let (c, v, a) = deviation(&self.own, &self.own_nominal[k + 1]);
        let dev = &mut self.deviations;
        *dev = (dev.0.max(c.abs()), dev.1.max(v.abs()), dev.2.max(a.abs()));
        self.second += 1;
        self.log_likelihood += log_likelihood;
        let summary = self.monitor.summary();
        Ok(StepOutcome {
            t_s: self.second as f64,
            log_likelihood,
            disturbance: d,
            nmac: summary.nmac,
            miss_distance: if summary.nmac {
                0.0
            } else {
                self.monitor.min_cylinder_ratio()
            },
            min_hsep_ft: summary.min_hsep_ft,
            min_vsep_ft: summary.min_vsep_ft,
            done: self.is_done(),
        })
    }

    /// The run's record and details from the flight so far (call it once [`Self::is_done`]; an
    /// unfinished flight is scored on the seconds flown).
    pub fn finish(self) -> EncounterRun {
        self.finish_traced().0
    }

    /// [`Self::finish`] and the trace recorded since [`Self::record_trace`] (empty without).
    pub fn finish_traced(self) -> (EncounterRun, Vec<TraceStep>) {
        let separation = self.monitor.summary();
        let deviations = self.deviations;
        let trace = self.trace.clone().unwrap_or_default();
        (self.run_of(separation, deviations), trace)
    }

    /// The run of an encounter where neither aircraft is equipped: its nominal flight, flown at
    /// [`Self::reset`] (stepping it with [`Disturbance::Nominal`] to the end gives the same).
    pub fn nominal_run(self) -> EncounterRun {
        let nominal = self.nominal;
        self.run_of(nominal, (0.0, 0.0, 0.0))
    }

    fn run_of(&self, separation: SeparationSummary, deviations: (f64, f64, f64)) -> EncounterRun {
        let encounter = self.encounter;
        let config = self.config;
        let nominal = self.nominal;
        let own_equipped = self.own_system.is_some();
        let int_equipped = self.int_system.is_some();
        let own_alerts = self
            .own_system
            .as_ref()
            .map(|s| s.stats)
            .unwrap_or_default();
        let intruder_alerts = self
            .int_system
            .as_ref()
            .map(|s| s.stats)
            .unwrap_or_default();
        let p_nmac = p_nmac_of(&separation, config.altimetry, own_equipped, int_equipped);
        let p_nmac_nominal = p_nmac_of(&nominal, config.altimetry, false, false);
        let tca = &separation.at_tca;
        let first_alert_s = own_alerts.first_alert();
        let [speed, horizontal, vertical] = own_alerts.by_dimension;
        let record = EncounterRecord {
            index: self.index,
            id: encounter.id,
            weight: encounter.weight,
            p_nmac,
            p_nmac_nominal,
            nmac: separation.nmac,
            nmac_nominal: nominal.nmac,
            alerted: own_alerts.alerted(),
            first_alert_s,
            alert_lead_s: first_alert_s.map(|t| nominal.at_cpa.t_s - t),
            min_hsep_ft: separation.min_hsep_ft,
            min_vsep_ft: separation.min_vsep_ft,
            hmd_ft: tca.dx_ft.hypot(tca.dy_ft),
            vmd_ft: tca.dh_ft.abs(),
            tca_s: tca.t_s,
            cpa_s: separation.at_cpa.t_s,
            rel_heading_deg: separation
                .at_cpa
                .rel_heading_rad
                .to_degrees()
                .rem_euclid(360.0)
                + 0.0,
            speed_alerted: own_alerts.first_alert_s[0].is_some(),
            speed_first_alert_s: own_alerts.first_alert_s[0],
            horizontal_alerted: own_alerts.first_alert_s[1].is_some(),
            horizontal_first_alert_s: own_alerts.first_alert_s[1],
            vertical_alerted: own_alerts.first_alert_s[2].is_some(),
            vertical_first_alert_s: own_alerts.first_alert_s[2],
            intruder_alerted: intruder_alerts.alerted(),
            intruder_first_alert_s: intruder_alerts.first_alert(),
            advisory_changes: own_alerts.changes,
            reversals: own_alerts.reversals,
            strengthenings: own_alerts.strengthenings,
            cross_track_dev_ft: deviations.0,
            vertical_dev_ft: deviations.1,
            along_track_dev_ft: deviations.2,
            intruder_nacp: self.intruder_nacp.number(),
            speed_changes: speed.changes,
            speed_strengthenings: speed.strengthenings,
            speed_reversals: speed.reversals,
            speed_realerts: speed.realerts,
            speed_first_change_s: speed.first_change_s,
            speed_alert_s: speed.alert_s,
            speed_alert_span_s: speed.alert_span_s,
            horizontal_changes: horizontal.changes,
            horizontal_strengthenings: horizontal.strengthenings,
            horizontal_reversals: horizontal.reversals,
            horizontal_realerts: horizontal.realerts,
            horizontal_first_change_s: horizontal.first_change_s,
            horizontal_alert_s: horizontal.alert_s,
            horizontal_alert_span_s: horizontal.alert_span_s,
            vertical_changes: vertical.changes,
            vertical_strengthenings: vertical.strengthenings,
            vertical_reversals: vertical.reversals,
            vertical_realerts: vertical.realerts,
            vertical_first_change_s: vertical.first_change_s,
            vertical_alert_s: vertical.alert_s,
            vertical_alert_span_s: vertical.alert_span_s,
        };
        EncounterRun {
            record,
            separation,
            nominal,
            own_alerts,
            intruder_alerts,
        }
    }
}
