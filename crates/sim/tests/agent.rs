//! The external agent's seat (`casx_sim::agent`) with the `-tiny` presets solved in the test:
//! answering what the table answers flies `casx simulate`'s run bit for bit (V, H, S, against
//! unequipped and equipped intruders); with one belief sample the table's greedy advisory at the
//! decision's state is that answer; other answers change the flight; misuse is refused by name.

use casx_encounters::Encounter;
use casx_sim::{
    AdvisoryLogic, AgentLogic, AgentStepper, Dimension, EncounterRun, Equipage, LogicSet,
    SimConfig, SimError, TableLogic, simulate_encounter,
};

mod common;
use common::{encounters, set, tables};

use Dimension::{Horizontal as H, Speed as S, Vertical as V};

/// The agent's seat for `agent` (its table) and the other dimensions as their tables.
fn agent_set(
    dims: &[Dimension],
    agent: Option<Dimension>,
) -> LogicSet<AgentLogic<&'static TableLogic>> {
    LogicSet::new(dims.iter().map(|&d| {
        let table = &tables()[d.slot()];
        if Some(d) == agent {
            AgentLogic::agent(table)
        } else {
            AgentLogic::logic(table)
        }
    }))
    .expect("set")
}

/// Fly `encounter` with the agent answering `answer(decision)`; the run and the decisions.
fn fly_agent(
    encounter: &Encounter,
    dim: Dimension,
    intruder: &[Dimension],
    config: &SimConfig,
    seed: u64,
    answer: impl Fn(&casx_sim::Decision) -> usize,
) -> (EncounterRun, Vec<casx_sim::Decision>) {
    let own = agent_set(&[dim], Some(dim));
    let int = agent_set(intruder, None);
    let equipage = Equipage {
        own: &own,
        intruder: &int,
    };
    let mut stepper =
        AgentStepper::reset(encounter, encounter.id, equipage, config, seed, dim).expect("reset");
    let mut decisions = Vec::new();
    let mut seconds = stepper.lead_in().len();
    while let Some(decision) = stepper.decision() {
        let a = answer(decision);
        let step = stepper.act(a).expect("act");
        seconds += step.outcomes.len();
        assert_eq!(
            step.outcomes.last().unwrap().done,
            stepper.decision().is_none()
        );
        decisions.push(step.decision);
    }
    assert_eq!(seconds, encounter.own.commands.len());
    (stepper.finish(), decisions)
}

#[test]
fn answering_the_tables_choice_is_the_closed_loop_bit_for_bit() {
    let encounters = encounters();
    let config = SimConfig::default();
    let (mut alerted, mut decided) = (0, 0);
    for dim in [V, H, S] {
        for intruder in [vec![], vec![dim]] {
            let (own_set, int_set) = (set(&[dim]), set(&intruder));
            let equipage = Equipage {
                own: &own_set,
                intruder: &int_set,
            };
            for e in &encounters {
                let expected = simulate_encounter(e, e.id, equipage, &config, 23).expect("run");
                let (run, decisions) =
                    fly_agent(e, dim, &intruder, &config, 23, |d| d.logic_choice);
                let what = format!("{dim:?} vs {intruder:?}, encounter {}", e.id);
                // Debug prints every f64 in its shortest round-trip form: equal text, equal bits.
                assert_eq!(
                    format!("{:?}", run.record),
                    format!("{:?}", expected.record),
                    "{what}"
                );
                assert_eq!(run.own_alerts, expected.own_alerts, "{what}");
                // Decisions come once a track is established (3 reports), one a second at most.
                assert!(decisions.iter().all(|d| d.t_s >= 2.0), "{what}");
                assert!(decisions.windows(2).all(|w| w[1].t_s > w[0].t_s), "{what}");
                alerted += usize::from(run.record.alerted);
                decided += decisions.len();
            }
        }
    }
    assert!(
        alerted >= 12,
        "only {alerted} flights alerted: too little was compared"
    );
    assert!(decided >= 200, "only {decided} decisions");
}

#[test]
fn greedy_on_the_table_at_the_decisions_state_is_the_tables_choice() {
    // One belief sample: the table is queried at the tracker's mean, the decision's state.
    let config = SimConfig {
        belief_samples: 1,
        ..SimConfig::default()
    };
    let logic = tables()[V.slot()].inner();
    let mut compared = 0;
    let mut alerts = 0;
    for e in &encounters() {
        let (_, decisions) = fly_agent(e, V, &[], &config, 5, |d| d.logic_choice);
        for d in &decisions {
            assert_eq!(d.belief.len(), 1);
            let state = d.belief[0].1;
            // The `casx policy` row of the state: beyond the last layer for no threat.
            let tau_s = logic.tau_s(&state).unwrap_or(logic.tau_max_s() + 1.0);
            let query = casx_logics::PolicyQuery {
                state,
                tau_s,
                prev: d.previous,
            };
            let mut q = vec![0.0; logic.n_actions()];
            let greedy = logic.policy(&query, false, &mut q);
            assert_eq!(greedy, d.logic_choice, "encounter {} at {} s", e.id, d.t_s);
            compared += 1;
            alerts += usize::from(greedy != 0);
        }
    }
    assert!(
        compared >= 100 && alerts >= 5,
        "{compared} decisions, {alerts} alerts"
    );
}

#[test]
fn other_answers_change_the_flight() {
    let config = SimConfig::default();
    let e = &encounters()[0];
    let climb = tables()[V.slot()]
        .advisories()
        .iter()
        .position(|a| a.name == "CL1500")
        .expect("CL1500");
    let (closed, _) = fly_agent(e, V, &[], &config, 3, |d| d.logic_choice);
    let (run, decisions) = fly_agent(e, V, &[], &config, 3, |_| climb);
    let first = decisions.first().expect("a decision").t_s;
    assert_eq!(run.record.first_alert_s, Some(first));
    assert!(run.record.vertical_dev_ft > 500.0, "{:?}", run.record);
    assert_ne!(format!("{:?}", run.record), format!("{:?}", closed.record));
    // Every decision after the first sees the climb in force.
    assert!(decisions[1..].iter().all(|d| d.previous == climb));
}

#[test]
fn misuse_is_refused_by_name() {
    let config = SimConfig::default();
    let e = &encounters()[0];
    let own = agent_set(&[V], Some(V));
    let int = agent_set(&[], None);
    let equipage = Equipage {
        own: &own,
        intruder: &int,
    };
    let mut stepper = AgentStepper::reset(e, 0, equipage, &config, 1, V).expect("reset");
    let n = stepper.advisories().len();
    let err = stepper.act(n).expect_err("out of range");
    assert!(
        matches!(
            err,
            SimError::InvalidConfig {
                field: "advisory",
                ..
            }
        ),
        "{err}"
    );
    while stepper.decision().is_some() {
        stepper.act(0).expect("act");
    }
    let err = stepper.act(0).expect_err("ended");
    assert!(
        matches!(err, SimError::InvalidConfig { field: "act", .. }),
        "{err}"
    );
    // No agent seat for the dimension asked.
    let err = AgentStepper::reset(e, 0, equipage, &config, 1, H)
        .err()
        .expect("no seat");
    assert!(
        matches!(err, SimError::InvalidConfig { field: "own", .. }),
        "{err}"
    );
    let plain = agent_set(&[V], None);
    let err = AgentStepper::reset(
        e,
        0,
        Equipage {
            own: &plain,
            intruder: &int,
        },
        &config,
        1,
        V,
    )
    .err()
    .expect("not an agent");
    assert!(
        matches!(err, SimError::InvalidConfig { field: "own", .. }),
        "{err}"
    );
}
