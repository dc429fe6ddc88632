//! `casx_sim::bench::fly_set` (what `casx bench step` times), with the `-tiny` presets solved in
//! the test: the agent's seat answering the logic's choices flies `simulate_encounter`'s flights
//! (V and S+V+H, against unequipped and equipped intruders); the stepper flies every second of
//! every encounter and scores the disturbances it drew.

use casx_sim::bench::{StepApi, fly_set};
use casx_sim::{Dimension, DisturbanceModel, Equipage, SimConfig, SimError};

mod common;
use common::{encounters, set};

use Dimension::{Horizontal as H, Speed as S, Vertical as V};

#[test]
fn the_modes_fly_the_same_encounters() {
    let encounters = encounters();
    let config = SimConfig::default();
    for (own, intruder) in [(&[V][..], &[][..]), (&[S, V, H], &[V])] {
        let (own, intruder) = (set(own), set(intruder));
        let equipage = Equipage {
            own: &own,
            intruder: &intruder,
        };
        let fly = |api| {
            fly_set(
                encounters.iter().cloned().map(Ok::<_, SimError>),
                equipage,
                &config,
                3,
                api,
            )
            .expect("fly")
        };
        let simulated = fly(StepApi::Simulate);
        let agent = fly(StepApi::Agent);
        assert_eq!(simulated.encounters, encounters.len() as u64);
        assert!(simulated.seconds > 0);
        assert_eq!(
            (agent.seconds, agent.nmacs, agent.min_hsep_sum_ft.to_bits()),
            (
                simulated.seconds,
                simulated.nmacs,
                simulated.min_hsep_sum_ft.to_bits()
            )
        );
        let perturbed = fly(StepApi::Stepper(DisturbanceModel::default()));
        let as_given = fly(StepApi::Stepper(DisturbanceModel::SURVEILLANCE_ONLY));
        for stepped in [perturbed, as_given] {
            assert_eq!(stepped.seconds, simulated.seconds);
            assert!(stepped.log_likelihood_sum.is_finite() && stepped.log_likelihood_sum < 0.0);
            assert_eq!(simulated.log_likelihood_sum, 0.0);
        }
        // The command perturbations add values to every second's likelihood.
        assert!(perturbed.log_likelihood_sum < as_given.log_likelihood_sum);
    }
}

#[test]
fn the_agent_needs_an_ownship_logic() {
    let (none, v) = (set(&[]), set(&[V]));
    let err = fly_set(
        encounters().into_iter().map(Ok::<_, SimError>),
        Equipage {
            own: &none,
            intruder: &v,
        },
        &SimConfig::default(),
        0,
        StepApi::Agent,
    )
    .expect_err("no seat");
    assert!(err.to_string().contains("agent"), "{err}");
}
