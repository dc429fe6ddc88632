//! Closed-loop behaviour with the logics' `-tiny` presets solved in the test (seconds): the
//! paper's head-on findings, large misses, the no-CAS closed form, and coordination.

use casx_dynamics::{AircraftKind, AircraftState, Command};
use casx_encounters::{Encounter, EncounterTrack, NominalGeometry};
use casx_sim::{Dimension, Equipage, LogicSet, Sense, SimConfig, TableLogic, simulate_encounter};
use std::f64::consts::PI;
use std::sync::OnceLock;

fn solve(preset: &str) -> TableLogic {
    let config = casx_logics::presets::preset_config(preset).expect("preset");
    let solution =
        casx_logics::solve(&config, u64::MAX, &mut casx_mdp::solver::NoObserver).expect("solve");
    TableLogic::new(casx_logics::OnlineLogic::from_table(solution.table, preset).expect("table"))
}

/// The three tiny tables, solved once per test binary.
fn tables() -> &'static [TableLogic; 3] {
    static TABLES: OnceLock<[TableLogic; 3]> = OnceLock::new();
    TABLES.get_or_init(|| {
        [
            solve("speed-tiny"),
            solve("horizontal-tiny"),
            solve("vertical-tiny"),
        ]
    })
}

/// A logic set of the tiny tables for the given dimensions (the tables are shared by reference).
fn set(dims: &[Dimension]) -> LogicSet<&'static TableLogic> {
    LogicSet::new(dims.iter().map(|d| &tables()[d.slot()])).expect("set")
}

fn track(x: f64, y: f64, h: f64, heading: f64, speed: f64, seconds: usize) -> EncounterTrack {
    EncounterTrack {
        kind: AircraftKind::FixedWing,
        initial: AircraftState {
            x_ft: x,
            y_ft: y,
            h_ft: h,
            ground_speed_fps: speed,
            heading_rad: heading,
            vertical_rate_fps: 0.0,
        },
        commands: vec![Command::default(); seconds],
    }
}

/// Head-on at 200 ft/s each, closest approach at t = 40 s with lateral offset `offset_ft` and
/// the intruder `dh_ft` above; 60 s long.
fn head_on(id: u64, offset_ft: f64, dh_ft: f64) -> Encounter {
    Encounter {
        id,
        weight: 1.0,
        own: track(0.0, 0.0, 5000.0, 0.0, 200.0, 60),
        intruder: track(16_000.0, offset_ft, 5000.0 + dh_ft, PI, 200.0, 60),
        nominal: NominalGeometry {
            hmd_ft: offset_ft.abs(),
            vmd_ft: dh_ft.abs(),
            tca_s: 40.0,
            rel_heading_rad: PI,
        },
        variables: vec![],
    }
}

fn fly(
    e: &Encounter,
    own: &[Dimension],
    intruder: &[Dimension],
    seed: u64,
) -> casx_sim::EncounterRun {
    let (own, intruder) = (set(own), set(intruder));
    simulate_encounter(
        e,
        0,
        Equipage {
            own: &own,
            intruder: &intruder,
        },
        &SimConfig::default(),
        seed,
    )
    .expect("run")
}

use Dimension::{Horizontal as H, Speed as S, Vertical as V};

#[test]
fn co_altitude_head_on_without_cas_is_an_nmac() {
    let run = fly(&head_on(1, 0.0, 0.0), &[], &[], 1);
    assert!(run.record.nmac && run.record.nmac_nominal);
    assert!(!run.record.alerted);
    assert!(run.record.min_hsep_ft < 1e-6, "{}", run.record.min_hsep_ft);
    assert!((run.record.cpa_s - 40.0).abs() < 1e-9);
    assert!((run.record.rel_heading_deg - 180.0).abs() < 1e-9);
}

#[test]
fn no_cas_p_nmac_equals_the_closed_form() {
    // Intruder 50 ft above, zero lateral offset, mean altitude 5025 ft: layer 5000-10000 ft
    // (lambda1 43, lambda2 69, P(lambda1) 0.345), both unequipped. For a difference D of two
    // Laplace errors, P(D > z) = (1/2) e^(-z/l) (1 + z/(2l)) for equal scales l and
    // (a^2 e^(-z/a) - b^2 e^(-z/b)) / (2 (a^2 - b^2)) otherwise; the true separation is within
    // 100 ft when -150 < D < 50, probability 1 - P(D > 50) - P(D > 150).
    let tail = |z: f64, a: f64, b: f64| -> f64 {
        if a == b {
            0.5 * (-z / a).exp() * (1.0 + z / (2.0 * a))
        } else {
            (a * a * (-z / a).exp() - b * b * (-z / b).exp()) / (2.0 * (a * a - b * b))
        }
    };
    let within = |a: f64, b: f64| 1.0 - tail(50.0, a, b) - tail(150.0, a, b);
    let (p1, p2) = (0.345, 0.655);
    let expected = p1 * p1 * within(43.0, 43.0)
        + 2.0 * p1 * p2 * within(43.0, 69.0)
        + p2 * p2 * within(69.0, 69.0);
    let run = fly(&head_on(2, 0.0, 50.0), &[], &[], 1);
    assert!(
        (run.record.p_nmac - expected).abs() < 1e-12,
        "{} vs {expected}",
        run.record.p_nmac
    );
    assert_eq!(run.record.p_nmac, run.record.p_nmac_nominal);
    assert!((run.record.vmd_ft - 50.0).abs() < 1e-9);
    // Equipped ownship (lambda1 for it) against the same encounter's nominal flight: the
    // nominal figure is still the both-unequipped one.
    let run = fly(&head_on(2, 0.0, 50.0), &[H], &[], 1);
    assert!((run.record.p_nmac_nominal - expected).abs() < 1e-12);
}

#[test]
fn head_on_is_resolved_by_h_v_and_vh() {
    for dims in [&[H][..], &[V], &[V, H]] {
        for seed in 1..=3 {
            let run = fly(&head_on(3, 0.0, 0.0), dims, &[], seed);
            assert!(run.record.alerted, "{dims:?} seed {seed}: no alert");
            assert!(
                !run.record.nmac,
                "{dims:?} seed {seed}: NMAC, min hsep {} vsep {}",
                run.record.min_hsep_ft, run.record.min_vsep_ft
            );
            assert!(
                run.record.p_nmac < run.record.p_nmac_nominal,
                "{dims:?}: {:?}",
                run.record
            );
        }
    }
}

#[test]
fn head_on_is_not_resolved_by_speed_alone() {
    // A speed change only shifts the time of a co-altitude head-on, never its geometry.
    for seed in 1..=3 {
        let run = fly(&head_on(4, 0.0, 0.0), &[S], &[], seed);
        assert!(
            run.record.speed_alerted,
            "seed {seed}: the speed logic did not alert"
        );
        assert!(
            run.record.nmac,
            "seed {seed}: min hsep {}",
            run.record.min_hsep_ft
        );
    }
}

#[test]
fn large_miss_never_alerts() {
    // 5 NM lateral offset, co-altitude: far outside every logic's threat volume.
    for seed in 1..=3 {
        let run = fly(&head_on(5, 30_000.0, 0.0), &[S, H, V], &[], seed);
        assert!(!run.record.alerted && !run.record.nmac, "{:?}", run.record);
        assert_eq!(run.record.cross_track_dev_ft, 0.0);
        assert_eq!(run.record.p_nmac, 0.0);
    }
}

#[test]
fn coordinated_head_on_senses_are_complementary() {
    let mut checked = 0;
    for seed in 1..=6 {
        let run = fly(&head_on(6, 0.0, 0.0), &[V], &[V], seed);
        let (own, int) = (
            run.own_alerts.first_sense[V.slot()],
            run.intruder_alerts.first_sense[V.slot()],
        );
        assert!(
            own.is_some() && int.is_some(),
            "seed {seed}: both should alert: {own:?} {int:?}"
        );
        // The follower's first sense answers the leader's sense in force then: the ownship's
        // first sense unless it reversed (noise can flip a first advisory in the next second).
        if run.own_alerts.reversals == 0 && run.intruder_alerts.reversals == 0 {
            checked += 1;
            assert!(
                matches!(
                    (own, int),
                    (Some(Sense::Up), Some(Sense::Down)) | (Some(Sense::Down), Some(Sense::Up))
                ),
                "seed {seed}: vertical senses {own:?} {int:?}: {:?} {:?}",
                run.own_alerts,
                run.intruder_alerts
            );
        }
        assert!(!run.record.nmac);
        let run = fly(&head_on(7, 0.0, 0.0), &[H], &[H], seed);
        let (own, int) = (
            run.own_alerts.first_sense[H.slot()],
            run.intruder_alerts.first_sense[H.slot()],
        );
        // Head-on: turning the same way in each aircraft's own frame separates them.
        assert!(
            own.is_some() && own == int,
            "seed {seed}: horizontal senses {own:?} {int:?}"
        );
        assert!(!run.record.nmac);
    }
    assert!(checked >= 3, "only {checked} seeds without a reversal");
}

#[test]
fn deviation_is_measured_against_the_nominal_path() {
    let run = fly(&head_on(8, 0.0, 0.0), &[H], &[], 1);
    assert!(run.record.cross_track_dev_ft > 100.0, "{:?}", run.record);
    assert_eq!(run.record.vertical_dev_ft, 0.0);
    let run = fly(&head_on(8, 0.0, 0.0), &[V], &[], 1);
    assert!(
        run.record.vertical_dev_ft > 50.0 && run.record.cross_track_dev_ft < 1e-6,
        "{:?}",
        run.record
    );
}

#[test]
fn no_logic_is_queried_before_the_track_is_established() {
    // A head-on that starts 4000 ft apart (CPA after 10 s): every logic wants to alert at once.
    let close = Encounter {
        intruder: track(4_000.0, 0.0, 5000.0, PI, 200.0, 30),
        own: track(0.0, 0.0, 5000.0, 0.0, 200.0, 30),
        nominal: NominalGeometry {
            tca_s: 10.0,
            ..head_on(7, 0.0, 0.0).nominal
        },
        ..head_on(7, 0.0, 0.0)
    };
    let (own, unequipped) = (set(&[S, H, V]), set(&[]));
    let first_alert = |reports: u32| {
        let config = SimConfig {
            track_initiation_reports: reports,
            ..SimConfig::default()
        };
        let equipage = Equipage {
            own: &own,
            intruder: &unequipped,
        };
        simulate_encounter(&close, 0, equipage, &config, 3)
            .expect("run")
            .record
            .first_alert_s
    };
    // On the first report (the old behaviour) the logics alert at t = 0.
    assert_eq!(first_alert(1), Some(0.0));
    // By default the track needs 3 reports: the first query, and so the first alert, is at 2 s.
    assert_eq!(SimConfig::default().track_initiation_reports, 3);
    assert_eq!(first_alert(3), Some(2.0));
    assert_eq!(first_alert(5), Some(4.0));
    // Out of range is refused, naming the setting.
    let bad = SimConfig {
        track_initiation_reports: 0,
        ..SimConfig::default()
    };
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("track_initiation_reports")
    );
}

/// A vertical logic that answers from a script, one answer per query (then COC), with the
/// given minimum advisory duration and clear-of-conflict hysteresis: the closed loop's hold
/// rules, checked by hand.
struct ScriptedLogic {
    rule: casx_sim::rule::RuleLogic,
    script: Vec<usize>,
    calls: std::sync::atomic::AtomicUsize,
    hold_s: f64,
    clear_hold_s: f64,
}

impl casx_sim::AdvisoryLogic for ScriptedLogic {
    fn dimension(&self) -> Dimension {
        V
    }

    fn advisories(&self) -> &[casx_sim::AdvisoryInfo] {
        casx_sim::AdvisoryLogic::advisories(&self.rule)
    }

    fn advise(
        &self,
        _belief: &[(f64, casx_sim::RelativeState)],
        _previous: usize,
        _mask: casx_sim::logic::ActionMask,
    ) -> Result<usize, casx_sim::SimError> {
        let k = self
            .calls
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        Ok(self.script.get(k).copied().unwrap_or(0))
    }

    fn hold_s(&self) -> f64 {
        self.hold_s
    }

    fn clear_hold_s(&self) -> f64 {
        self.clear_hold_s
    }
}

/// The ownship's vertical advisory in force each second from t = 2 s (the first query) to 14 s,
/// and its advisory changes, flown with a scripted logic.
fn scripted_advisories(script: &[usize], hold_s: f64, clear_hold_s: f64) -> (Vec<String>, u32) {
    let logic = ScriptedLogic {
        rule: casx_sim::rule::RuleLogic::new(V),
        script: script.to_vec(),
        calls: Default::default(),
        hold_s,
        clear_hold_s,
    };
    let (own, unequipped) = (
        LogicSet::new([&logic]).expect("set"),
        LogicSet::<&ScriptedLogic>::default(),
    );
    let mut steps = Vec::new();
    let run = casx_sim::simulate_encounter_traced(
        &head_on(9, 0.0, 0.0),
        0,
        Equipage {
            own: &own,
            intruder: &unequipped,
        },
        &SimConfig::default(),
        1,
        Some(&mut steps),
    )
    .expect("run");
    let names = steps
        .iter()
        .filter(|s| (2.0..=14.0).contains(&s.t_s))
        .map(|s| s.own_advisories[V.slot()].clone().unwrap_or_default())
        .collect();
    (names, run.record.advisory_changes)
}

#[test]
fn minimum_advisory_duration_and_clear_hysteresis_by_hand() {
    // The script alternates: advisory 1 (climb), COC, 1, COC, 1, then COC for good.
    let script = [1, 0, 1, 0, 1, 0];
    let seq = |s: &str| s.split(' ').map(String::from).collect::<Vec<_>>();
    // The plain loop (hold one step, no hysteresis): every answer is in force for a second,
    // 5 changes after the first alert (COC, climb, COC, climb, COC).
    let (plain, changes) = scripted_advisories(&script, 1.0, 0.0);
    let climb = casx_sim::AdvisoryLogic::advisories(&casx_sim::rule::RuleLogic::new(V))[1]
        .name
        .clone();
    let c = climb.as_str();
    assert_eq!(
        plain,
        seq(&format!(
            "{c} COC {c} COC {c} COC COC COC COC COC COC COC COC"
        ))
    );
    assert_eq!(changes, 5);
    // A 3 s minimum duration: each advisory stays 3 s before the next query (t = 5, 9, 13);
    // COC is not held (the next query comes the next second).
    let (held, changes) = scripted_advisories(&script, 3.0, 0.0);
    assert_eq!(
        held,
        seq(&format!(
            "{c} {c} {c} COC {c} {c} {c} COC {c} {c} {c} COC COC"
        ))
    );
    assert_eq!(changes, 5);
    // A 3 s hysteresis: a COC answer ends the alert only after 3 s of COC answers (t = 7, 8,
    // 9 and 10: the alert ends at 10 s); the alternation never reaches the pilot.
    let (hysteresis, changes) = scripted_advisories(&script, 1.0, 3.0);
    assert_eq!(
        hysteresis,
        seq(&format!(
            "{c} {c} {c} {c} {c} {c} {c} {c} COC COC COC COC COC"
        ))
    );
    assert_eq!(changes, 1);
    // Both: the holds do not add up beyond what each demands.
    let (both, changes) = scripted_advisories(&script, 3.0, 3.0);
    assert_eq!(changes, 1, "{both:?}");
}

/// The ownship's behaviour in one dimension recomputed from a trace's advisory names alone:
/// the advisory in force each second, looked up in the logic's advisory list.
fn behaviour_from_trace(
    trace: &[casx_sim::TraceStep],
    dimension: Dimension,
) -> casx_sim::DimensionBehaviour {
    use casx_sim::AdvisoryLogic;
    let infos = tables()[dimension.slot()].advisories();
    let mut b = casx_sim::DimensionBehaviour::default();
    let mut prev = 0usize;
    for step in trace {
        let Some(name) = &step.own_advisories[dimension.slot()] else {
            return b;
        };
        let now = infos
            .iter()
            .position(|a| &a.name == name)
            .expect("a name of the logic's advisories");
        if now != prev {
            if b.first_alert_s.is_none() {
                b.first_alert_s = Some(step.t_s);
            } else {
                b.changes += 1;
                b.first_change_s.get_or_insert(step.t_s);
                b.realerts += u32::from(prev == 0);
                if prev != 0 && now != 0 {
                    let (p, n) = (&infos[prev], &infos[now]);
                    let reversed = matches!(
                        (p.sense, n.sense),
                        (Sense::Up, Sense::Down)
                            | (Sense::Down, Sense::Up)
                            | (Sense::Left, Sense::Right)
                            | (Sense::Right, Sense::Left)
                            | (Sense::Accelerate, Sense::Decelerate)
                            | (Sense::Decelerate, Sense::Accelerate)
                    );
                    b.reversals += u32::from(reversed);
                    b.strengthenings +=
                        u32::from(!reversed && p.sense == n.sense && n.strength > p.strength);
                }
            }
        }
        if now != 0 {
            b.alert_s += 1.0;
            b.alert_span_s = step.t_s + 1.0 - b.first_alert_s.expect("alerted");
        }
        prev = now;
    }
    b
}

#[test]
fn per_dimension_behaviour_agrees_with_the_trace() {
    // Head-ons and offset passes, alone and against an equipped intruder: the record's
    // per-dimension columns are what the second-by-second trace shows, and they add up to the
    // summed columns.
    let mut totals = casx_sim::DimensionBehaviour::default();
    let mut flown = 0;
    for (k, (offset, dh)) in [
        (0.0, 0.0),
        (300.0, 150.0),
        (-600.0, -250.0),
        (1200.0, 400.0),
    ]
    .into_iter()
    .enumerate()
    {
        for (own, intruder) in [
            (&[S, H, V][..], &[][..]),
            (&[V], &[]),
            (&[H], &[]),
            (&[S], &[]),
            (&[S, H, V], &[S, H, V]),
        ] {
            for seed in 1..=3 {
                let e = head_on(20 + k as u64, offset, dh);
                let (own_set, int_set) = (set(own), set(intruder));
                let mut trace = Vec::new();
                let run = casx_sim::simulate_encounter_traced(
                    &e,
                    0,
                    Equipage {
                        own: &own_set,
                        intruder: &int_set,
                    },
                    &SimConfig::default(),
                    seed,
                    Some(&mut trace),
                )
                .expect("run");
                let r = &run.record;
                let mut sums = (0, 0, 0);
                for d in Dimension::ALL {
                    let from_trace = behaviour_from_trace(&trace, d);
                    assert_eq!(
                        r.behaviour(d),
                        from_trace,
                        "{own:?} vs {intruder:?}, offset {offset}, dh {dh}, seed {seed}, {d:?}"
                    );
                    assert_eq!(
                        from_trace.first_alert_s,
                        run.own_alerts.first_alert_s[d.slot()]
                    );
                    sums.0 += from_trace.changes;
                    sums.1 += from_trace.reversals;
                    sums.2 += from_trace.strengthenings;
                    totals.changes += from_trace.changes;
                    totals.realerts += from_trace.realerts;
                    totals.strengthenings += from_trace.strengthenings;
                    totals.alert_s += from_trace.alert_s;
                }
                assert_eq!(
                    sums,
                    (r.advisory_changes, r.reversals, r.strengthenings),
                    "summed columns"
                );
                flown += 1;
            }
        }
    }
    assert_eq!(flown, 60);
    // The comparison saw changes, strengthenings, re-alerts and alert time, not only zeros.
    assert!(
        totals.changes > 0
            && totals.strengthenings > 0
            && totals.realerts > 0
            && totals.alert_s > 0.0,
        "{totals:?}"
    );
}

/// Each dimension's advisory names second by second, for one flight of the ownship's logics.
fn advisory_names(
    logics: &LogicSet<&TableLogic>,
    e: &Encounter,
    seed: u64,
) -> (casx_sim::EncounterRun, [Vec<String>; 3]) {
    let unequipped = LogicSet::<&TableLogic>::default();
    let mut steps = Vec::new();
    let run = casx_sim::simulate_encounter_traced(
        e,
        0,
        Equipage {
            own: logics,
            intruder: &unequipped,
        },
        &SimConfig::default(),
        seed,
        Some(&mut steps),
    )
    .expect("run");
    let names = Dimension::ALL.map(|d| {
        steps
            .iter()
            .map(|s| s.own_advisories[d.slot()].clone().unwrap_or_default())
            .collect()
    });
    (run, names)
}

#[test]
fn held_tiny_presets_hold_their_advisories_and_zeroed_holds_fly_as_the_paper_presets() {
    let held: Vec<TableLogic> = [
        "speed-hold-tiny",
        "horizontal-hold-tiny",
        "vertical-hold-tiny",
    ]
    .into_iter()
    .map(solve)
    .collect();
    for logic in &held {
        let online = logic.inner().online();
        assert_eq!((online.min_advisory_s, online.clear_hold_s), (8.0, 20.0));
    }
    // Co-altitude head-ons passing 0-400 ft abeam: each held logic's advisory, once issued,
    // stays at least 8 s, and once it has alerted it never returns to COC and alerts again
    // within 20 s.
    let mut alerted = 0;
    for (k, offset) in [0.0, 200.0, 400.0].into_iter().enumerate() {
        let e = head_on(20 + k as u64, offset, 0.0);
        for logic in &held {
            let d = casx_sim::AdvisoryLogic::dimension(logic);
            let set = LogicSet::new([logic]).expect("set");
            let (_, names) = advisory_names(&set, &e, 5);
            let seq = &names[d.slot()];
            let mut runs: Vec<(String, usize)> = Vec::new();
            for name in seq {
                match runs.last_mut() {
                    Some((last, n)) if last == name => *n += 1,
                    _ => runs.push((name.clone(), 1)),
                }
            }
            let first = runs.iter().position(|(a, _)| a != "COC");
            let Some(first) = first else { continue };
            alerted += 1;
            // Every advisory run but the one the flight ends in lasts 8 s or more.
            for (name, n) in &runs[first..runs.len() - 1] {
                if name != "COC" {
                    assert!(*n >= 8, "{d:?} {offset}: {runs:?}");
                }
            }
            // No COC gap between two advisories (a COC ends the alert after 20 s of COC, and
            // none of these flights re-alerts after that).
            let cleared = runs[first..].iter().position(|(a, _)| a == "COC");
            if let Some(c) = cleared {
                assert!(
                    runs[first + c..].iter().all(|(a, _)| a == "COC"),
                    "{d:?} {offset}: {runs:?}"
                );
            }
        }
    }
    assert!(alerted >= 6, "the held logics alert in these head-ons");
    // With the holds set to 0 a held preset flies exactly as its paper preset (the same table
    // values: only its name and online settings differ): the hold rules change nothing else.
    let paper = tables();
    for (logic, base) in held.into_iter().zip(paper.iter()) {
        let mut online = logic.inner().online().clone();
        online.min_advisory_s = 0.0;
        online.clear_hold_s = 0.0;
        online.coaltitude_ft = base.inner().online().coaltitude_ft;
        let zeroed = TableLogic::new(logic.into_inner().with_online(online).expect("online"));
        let e = head_on(30, 100.0, 0.0);
        let (a, names_a) = advisory_names(&LogicSet::new([&zeroed]).unwrap(), &e, 7);
        let (b, names_b) = advisory_names(&LogicSet::new([base]).unwrap(), &e, 7);
        assert_eq!(names_a, names_b);
        assert_eq!(a.record.p_nmac, b.record.p_nmac);
        assert_eq!(a.record.advisory_changes, b.record.advisory_changes);
    }
}
