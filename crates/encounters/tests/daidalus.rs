//! DAIDALUS scenarios from `../shared`: imported, flown again, and compared with the recorded
//! positions.

use casx_encounters::{DaidalusGenerator, DaidalusScenario, EncounterGenerator};

#[test]
fn imported_scenarios_fly_their_recorded_tracks() {
    let Some(dir) = casx_testutil::shared_path("data/daidalus-scenarios") else {
        return;
    };
    for (file, max_error_ft) in [
        ("H1.daa", 10.0),
        ("H0_0_120.xyz", 1.0),
        ("C1_0_120.daa", 200.0),
        ("C0_0_120.daa", 200.0),
    ] {
        let path = dir.join(file);
        let scenario = DaidalusScenario::from_file(&path).unwrap();
        let encounters = scenario.encounters().unwrap();
        assert!(!encounters.is_empty(), "{file}");
        let mut worst = 0.0f64;
        for (k, e) in encounters.iter().enumerate() {
            let recorded = [&scenario.aircraft[0].1, &scenario.aircraft[k + 1].1];
            for (track, states) in [(&e.own, recorded[0]), (&e.intruder, recorded[1])] {
                for (flown, rec) in track.states().iter().zip(states.iter()) {
                    worst =
                        worst.max((flown.x_ft - rec.state.x_ft).hypot(flown.y_ft - rec.state.y_ft));
                    worst = worst.max((flown.h_ft - rec.state.h_ft).abs());
                }
            }
        }
        eprintln!(
            "{file}: {} encounters, worst flown-vs-recorded error {worst:.2} ft",
            encounters.len()
        );
        // The flat-earth projection and 1 s commands reproduce the recorded tracks: exactly in the
        // Euclidean file, to a few ft north-south (H1, 38 NM), and to ~140 ft for the east-west
        // geodetic C scenarios (meridian convergence: the recorded tracks bend by the
        // great-circle heading change the local flat frame does not have).
        assert!(worst < max_error_ft, "{file}: {worst}");
        let g = DaidalusGenerator::from_file(&path).unwrap();
        assert_eq!(g.fixed_count(), Some(encounters.len() as u64));
    }
    // H1: ownship north at 200 kt, intruder south at 600 kt, same longitude offset: a head-on.
    let e = &DaidalusScenario::from_file(&dir.join("H1.daa"))
        .unwrap()
        .encounters()
        .unwrap()[0];
    assert!(
        (e.nominal.rel_heading_rad.abs() - std::f64::consts::PI).abs() < 1e-3,
        "{:?}",
        e.nominal
    );
    assert!(e.nominal.vmd_ft < 1e-6);
}
