//! The real model files parse, and OpSuit encounters from them have the promised geometry.

use casx_dynamics::AircraftKind;
use casx_encounters::{
    BayesNetModel, EncounterGenerator, MODEL_FILES, ModelLocator, SampleStats, load_opsuit,
};

#[test]
fn every_pinned_model_file_parses() {
    let Some(dir) = casx_testutil::encounter_model_dir() else {
        return;
    };
    for spec in MODEL_FILES {
        let m = BayesNetModel::from_file(&dir.join(spec.name)).unwrap();
        assert!(m.variable_count() >= 6, "{}", spec.name);
        assert!(!m.temporal_map().is_empty(), "{}", spec.name);
        // Every file's \dot h has a zero bin (level flight is exactly 0).
        let hdot = m
            .variable_index("\\dot h")
            .or_else(|| m.variable_index("\\dot h_1"))
            .unwrap();
        assert!(m.zero_bin(hdot).is_some(), "{}", spec.name);
    }
}

#[test]
fn opsuit_geometry_and_weights() {
    let Some(dir) = casx_testutil::encounter_model_dir() else {
        return;
    };
    let locator = ModelLocator {
        search_dirs: vec![dir],
        cache_dir: std::env::temp_dir().join("casx-test-no-cache"),
        base_url: "http://127.0.0.1:9".into(),
        allow_download: false,
    };
    let (generator, _) = load_opsuit(&locator).unwrap();
    let mut stats = SampleStats::default();
    let mut weights = Vec::new();
    for i in 0..300 {
        let e = generator.generate(17, i, &mut stats);
        assert_eq!(e.own.kind, AircraftKind::Rotorcraft);
        assert_eq!(e.intruder.kind, AircraftKind::FixedWing);
        assert!(
            e.nominal.hmd_ft <= 10_000.0 + 1e-6 && e.nominal.vmd_ft <= 2_000.0 + 1e-6,
            "{:?}",
            e.nominal
        );
        assert!((e.nominal.hmd_ft - e.variables[2]).abs() < 1e-6);
        assert!((e.nominal.vmd_ft - e.variables[3].abs()).abs() < 1e-6);
        assert!(e.own.states().iter().all(|s| s.h_ft >= 50.0 - 1e-6));
        // Weight = mean |v_rel| / (v1 + v2): between 2/pi (equal speeds) and 1.
        assert!(
            e.weight >= 2.0 / std::f64::consts::PI - 1e-12 && e.weight <= 1.0 + 1e-12,
            "{}",
            e.weight
        );
        weights.push(e.weight);
        assert_eq!(e, generator.generate(17, i, &mut SampleStats::default()));
    }
    let mean = weights.iter().sum::<f64>() / weights.len() as f64;
    eprintln!("OpSuit: mean weight {mean:.3}; {stats:?}");
}
