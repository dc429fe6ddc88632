//! The stepping simulator with the `-tiny` presets solved in the test: its nominal disturbance
//! is the run `casx simulate` makes (the runner's record, bit for bit, and the same trace), for
//! V, H, S and a blend, against unequipped and equipped intruders; recorded disturbances replay;
//! the log-likelihoods have their closed-form values; NMAC, miss distance and the end are
//! reported.

use casx_encounters::Encounter;
use casx_sim::disturbance::log_standard_normal;
use casx_sim::{
    AltimetryMode, Dimension, Disturbance, DisturbanceModel, EncounterStepper, Equipage, LogicSet,
    SimConfig, StepDisturbance, TableLogic, simulate_batch, simulate_encounter_traced,
};
use std::f64::consts::PI;

mod common;
use common::{encounters, set};

use Dimension::{Horizontal as H, Speed as S, Vertical as V};

/// The logic sets flown: V, H, S and the blend, each against an unequipped and an equipped
/// (same logics) intruder.
fn equipages() -> Vec<(Vec<Dimension>, Vec<Dimension>)> {
    let mut out = Vec::new();
    for own in [vec![V], vec![H], vec![S], vec![S, V, H]] {
        out.push((own.clone(), vec![]));
        out.push((own.clone(), own));
    }
    out
}

/// Step `encounter` to its end with `disturbance(second)`; the run, its trace and the outcomes.
fn step_through(
    encounter: &Encounter,
    own: &LogicSet<&'static TableLogic>,
    intruder: &LogicSet<&'static TableLogic>,
    config: &SimConfig,
    seed: u64,
    model: DisturbanceModel,
    disturbance: impl Fn(usize) -> Disturbance,
) -> (
    casx_sim::EncounterRun,
    Vec<casx_sim::TraceStep>,
    Vec<casx_sim::StepOutcome>,
) {
    let mut stepper = EncounterStepper::reset(
        encounter,
        encounter.id,
        Equipage { own, intruder },
        config,
        seed,
    )
    .expect("reset")
    .with_model(model)
    .expect("model");
    stepper.record_trace();
    let mut outcomes = Vec::new();
    while !stepper.is_done() {
        let k = stepper.seconds_flown();
        outcomes.push(stepper.step(&disturbance(k)).expect("step"));
    }
    let (run, trace) = stepper.finish_traced();
    (run, trace, outcomes)
}

#[test]
fn nominal_steps_are_the_simulate_run_bit_for_bit() {
    let encounters = encounters();
    let mut alerted = 0;
    for altimetry in [AltimetryMode::Analytic, AltimetryMode::Sampled] {
        let config = SimConfig {
            altimetry,
            ..SimConfig::default()
        };
        for (own_dims, int_dims) in equipages() {
            let (own, intruder) = (set(&own_dims), set(&int_dims));
            let equipage = Equipage {
                own: &own,
                intruder: &intruder,
            };
            // What `casx simulate` writes: the runner's records, in index order.
            let records = simulate_batch(&encounters, 0, equipage, &config, 17).expect("batch");
            for (i, e) in encounters.iter().enumerate() {
                let (mut run, trace, outcomes) = step_through(
                    e,
                    &own,
                    &intruder,
                    &config,
                    17,
                    DisturbanceModel::default(),
                    |_| Disturbance::Nominal,
                );
                run.record.index = i as u64;
                // Debug prints every f64 in its shortest round-trip form: equal text, equal bits.
                let what = format!("{own_dims:?} vs {int_dims:?}, encounter {i}, {altimetry:?}");
                assert_eq!(
                    format!("{:?}", run.record),
                    format!("{:?}", records[i]),
                    "{what}"
                );
                let mut steps = Vec::new();
                simulate_encounter_traced(e, i as u64, equipage, &config, 17, Some(&mut steps))
                    .expect("traced");
                assert_eq!(format!("{trace:?}"), format!("{steps:?}"), "{what}");
                assert_eq!(outcomes.len(), e.own.commands.len(), "{what}");
                assert!(outcomes.last().unwrap().done);
                assert!(outcomes.iter().all(|o| o.log_likelihood.is_finite()));
                // Nominal: no command perturbation.
                assert!(
                    outcomes
                        .iter()
                        .all(|o| o.disturbance.own_command == [0.0; 3]
                            && o.disturbance.intruder_command == [0.0; 3])
                );
                alerted += usize::from(run.record.alerted);
            }
        }
    }
    assert!(
        alerted >= 40,
        "only {alerted} flights alerted: too little was compared"
    );
}

#[test]
fn recorded_disturbances_replay_the_flight() {
    let encounters = encounters();
    let config = SimConfig::default();
    for (own_dims, int_dims) in [(vec![V], vec![]), (vec![S, V, H], vec![V])] {
        let (own, intruder) = (set(&own_dims), set(&int_dims));
        for e in &encounters {
            let seeded = |k: usize| Disturbance::Seed(1000 + k as u64);
            let (run, _, outcomes) = step_through(
                e,
                &own,
                &intruder,
                &config,
                3,
                DisturbanceModel::default(),
                seeded,
            );
            let recorded: Vec<StepDisturbance> = outcomes.iter().map(|o| o.disturbance).collect();
            let (replay, _, replayed) = step_through(
                e,
                &own,
                &intruder,
                &config,
                3,
                DisturbanceModel::default(),
                |k| Disturbance::Explicit(recorded[k]),
            );
            assert_eq!(format!("{:?}", run.record), format!("{:?}", replay.record));
            assert_eq!(format!("{outcomes:?}"), format!("{replayed:?}"));
            // The seeded flight is not the nominal one: its commands were perturbed.
            let (nominal, _, _) = step_through(
                e,
                &own,
                &intruder,
                &config,
                3,
                DisturbanceModel::default(),
                |_| Disturbance::Nominal,
            );
            assert_ne!(run.record.min_hsep_ft, nominal.record.min_hsep_ft);
        }
    }
}

#[test]
fn log_likelihoods_have_their_closed_form() {
    let e = &encounters()[1];
    let config = SimConfig::default();
    let half_ln_2pi = 0.5 * (2.0 * PI).ln();
    let (v, none) = (set(&[V]), set(&[]));
    let cases: [(
        &LogicSet<&TableLogic>,
        &LogicSet<&TableLogic>,
        DisturbanceModel,
        f64,
    ); 4] = [
        // Equipped ownship: its 12 surveillance values and 6 command perturbations.
        (&v, &none, DisturbanceModel::default(), 18.0),
        (&v, &none, DisturbanceModel::SURVEILLANCE_ONLY, 12.0),
        // Both equipped: 24 surveillance values.
        (&v, &v, DisturbanceModel::SURVEILLANCE_ONLY, 24.0),
        // Nobody equipped: only the commands.
        (&none, &none, DisturbanceModel::default(), 6.0),
    ];
    for (own, intruder, model, values) in cases {
        // All-zero values: each counts ln phi(0) = -ln(2 pi) / 2.
        let (_, _, zero) = step_through(e, own, intruder, &config, 1, model, |_| {
            Disturbance::Explicit(StepDisturbance::ZERO)
        });
        for o in &zero {
            assert!(
                (o.log_likelihood + values * half_ln_2pi).abs() < 1e-12,
                "{o:?}"
            );
        }
        // Seeded values: the sum of the log densities of the values used, the rest zeroed.
        let (_, _, seeded) = step_through(e, own, intruder, &config, 1, model, |k| {
            Disturbance::Seed(k as u64)
        });
        for o in &seeded {
            let used = o.disturbance.values().filter(|z| *z != 0.0).count();
            assert_eq!(used as f64, values, "{o:?}");
            let expected: f64 = o
                .disturbance
                .values()
                .filter(|z| *z != 0.0)
                .map(log_standard_normal)
                .sum();
            assert!((o.log_likelihood - expected).abs() < 1e-9);
        }
    }
    // A step's likelihood is below that of all-zero values unless every value is zero.
    let (_, _, seeded) = step_through(e, &v, &none, &config, 1, DisturbanceModel::default(), |k| {
        Disturbance::Seed(k as u64)
    });
    assert!(
        seeded
            .iter()
            .all(|o| o.log_likelihood < -18.0 * half_ln_2pi)
    );
}

#[test]
fn nmac_miss_distance_and_the_end_are_reported() {
    // Co-altitude head-on, nobody equipped, no perturbation: NMAC when the horizontal
    // separation falls under 500 ft, about 38.75 s in (closing at 400 ft/s from 16,000 ft).
    let e = &encounters()[0];
    let config = SimConfig::default();
    let none = set(&[]);
    let mut stepper = EncounterStepper::reset(
        e,
        0,
        Equipage {
            own: &none,
            intruder: &none,
        },
        &config,
        1,
    )
    .unwrap()
    .with_model(DisturbanceModel::SURVEILLANCE_ONLY)
    .unwrap();
    let mut outcomes = Vec::new();
    while !stepper.is_done() {
        outcomes.push(stepper.step(&Disturbance::Nominal).unwrap());
    }
    let first_nmac = outcomes.iter().position(|o| o.nmac).expect("an NMAC");
    assert_eq!(outcomes[first_nmac].t_s, 39.0, "the second from 38 to 39 s");
    assert!(
        outcomes[first_nmac..]
            .iter()
            .all(|o| o.nmac && o.miss_distance == 0.0)
    );
    // Before: the miss distance is the horizontal separation over 500 ft (co-altitude) at the
    // end of each second, 16,000 - 400 t.
    for o in &outcomes[..first_nmac] {
        let expected = (16_000.0 - 400.0 * o.t_s) / 500.0;
        assert!((o.miss_distance - expected).abs() < 1e-9, "{o:?}");
    }
    assert!(outcomes.last().unwrap().done && !outcomes[0].done);
    assert_eq!(outcomes.len(), stepper.seconds_total());
    let err = stepper.step(&Disturbance::Nominal).unwrap_err().to_string();
    assert!(err.contains("before the encounter's end"), "{err}");
    // Stepped to the end, the unequipped pair's run is its nominal run.
    let stepped = stepper.finish();
    let nominal = EncounterStepper::reset(
        e,
        0,
        Equipage {
            own: &none,
            intruder: &none,
        },
        &config,
        1,
    )
    .unwrap()
    .nominal_run();
    assert_eq!(
        format!("{:?}", stepped.record),
        format!("{:?}", nominal.record)
    );
}

#[test]
fn bad_disturbances_are_refused_by_name() {
    let e = &encounters()[0];
    let config = SimConfig::default();
    let v = set(&[V]);
    let none = set(&[]);
    let mut stepper = EncounterStepper::reset(
        e,
        0,
        Equipage {
            own: &v,
            intruder: &none,
        },
        &config,
        1,
    )
    .unwrap();
    let mut bad = StepDisturbance::ZERO;
    bad.own_surveillance[1][2] = f64::NAN;
    let err = stepper
        .step(&Disturbance::Explicit(bad))
        .unwrap_err()
        .to_string();
    assert!(err.contains("disturbance"), "{err}");
    assert_eq!(stepper.seconds_flown(), 0, "nothing was flown");
    let model = DisturbanceModel {
        turn_rate_sd_radps: f64::INFINITY,
        ..DisturbanceModel::default()
    };
    let err = stepper
        .with_model(model)
        .err()
        .expect("refused")
        .to_string();
    assert!(err.contains("disturbance_model"), "{err}");
}
