//! Lead time (`tca_s`): an LLCEM encounter with a longer lead is the model's own 50 s window
//! flown after an extension, with the model's draws, commands and TCA geometry unchanged; the
//! rotorcraft sets put TCA where asked and go on past it.

use casx_encounters::track::fly;
use casx_encounters::{
    BayesNetModel, Encounter, EncounterGenerator, Extension, LLCEM_STEPS, LLCEM_TCA_S,
    LlcemGenerator, LlcemLead, LlcemModel, ModelLocator, SampleStats, generator_for,
};

fn llcem() -> Option<LlcemModel> {
    let path = casx_testutil::encounter_model_dir()?.join("cor_v1.txt");
    Some(LlcemModel::new(BayesNetModel::from_file(&path).unwrap()).unwrap())
}

fn encounter(generator: &LlcemGenerator, index: u64) -> Encounter {
    generator.generate(7, index, &mut SampleStats::default())
}

/// At each second from `from` on, in the ownship's TCA frame (origin and heading of the
/// ownship at TCA): the intruder's position relative to the ownship (along, across, up) and the
/// ownship's own position (along, across).
fn relative_track(e: &Encounter, from: usize) -> Vec<[f64; 5]> {
    let (own, intruder) = (fly(&e.own), fly(&e.intruder));
    let o = own[e.nominal.tca_s as usize];
    let (s, c) = o.heading_rad.sin_cos();
    let frame = |dx: f64, dy: f64| (c * dx + s * dy, -s * dx + c * dy);
    own[from..]
        .iter()
        .zip(&intruder[from..])
        .map(|(a, b)| {
            let (rx, ry) = frame(b.x_ft - a.x_ft, b.y_ft - a.y_ft);
            let (px, py) = frame(a.x_ft - o.x_ft, a.y_ft - o.y_ft);
            [rx, ry, b.h_ft - a.h_ft, px, py]
        })
        .collect()
}

#[test]
fn a_longer_lead_keeps_the_models_window_and_geometry() {
    let Some(model) = llcem() else { return };
    let window = LlcemGenerator::new(model.clone()).with_lead(LlcemLead::MODEL_WINDOW);
    for extension in [Extension::Straight, Extension::Dbn] {
        let lead = LlcemLead::new(150, extension).unwrap();
        assert_eq!(lead.extension_s(), 110);
        let long = LlcemGenerator::new(model.clone()).with_lead(lead);
        let p = long.describe().parameters;
        assert_eq!(p["tca_s"], serde_json::json!(150));
        assert_eq!(p["steps"], serde_json::json!(160));
        assert_eq!(p["extension"], serde_json::json!(extension.name()));
        for index in 0..200 {
            let (a, b) = (encounter(&window, index), encounter(&long, index));
            assert_eq!(a.variables, b.variables, "{index}: the model's draws moved");
            assert_eq!(a.weight, b.weight);
            assert_eq!(a.own.commands.len(), LLCEM_STEPS);
            assert_eq!(b.own.commands.len(), 110 + LLCEM_STEPS);
            assert_eq!(b.nominal.tca_s, 150.0);
            // The model's 50 s of commands are the same commands, bit for bit.
            assert_eq!(a.own.commands[..], b.own.commands[110..], "{index}");
            assert_eq!(
                a.intruder.commands[..],
                b.intruder.commands[110..],
                "{index}"
            );
            // The TCA geometry is the model's.
            assert!(
                (a.nominal.hmd_ft - b.nominal.hmd_ft).abs() < 1e-6,
                "{index}"
            );
            assert!(
                (a.nominal.vmd_ft - b.nominal.vmd_ft).abs() < 1e-6,
                "{index}"
            );
            let dpsi = (a.nominal.rel_heading_rad - b.nominal.rel_heading_rad).abs();
            assert!(dpsi < 1e-9, "{index}");
            if extension == Extension::Straight {
                // Holding the initial state: no turn, no speed change, the initial vertical rate.
                for c in &b.own.commands[..110] {
                    assert_eq!((c.turn_rate_radps, c.accel_fps2), (0.0, 0.0));
                    assert_eq!(c.vertical_rate_fps, a.own.commands[0].vertical_rate_fps);
                }
                // The model's window is flown exactly as without the extension.
                let (ra, rb) = (relative_track(&a, 0), relative_track(&b, 110));
                for (t, (p, q)) in ra.iter().zip(&rb).enumerate() {
                    let d: f64 = p.iter().zip(q).map(|(x, y)| (x - y).abs()).sum();
                    assert!(d < 1e-6, "{index} t = {t}: {p:?} vs {q:?}");
                }
            }
        }
    }
}

#[test]
fn the_dbn_extension_draws_its_own_rates_from_the_model() {
    let Some(model) = llcem() else { return };
    let lead = LlcemLead::new(150, Extension::Dbn).unwrap();
    let g = LlcemGenerator::new(model).with_lead(lead);
    let (mut turning, mut changing) = (0, 0);
    for index in 0..300 {
        let e = encounter(&g, index);
        let ext = &e.own.commands[..110];
        // The airspeed is held: the horizontal speed changes only with the climb angle, so a
        // second whose vertical rate does not change has no along-path acceleration.
        for k in 0..110 {
            if e.own.commands[k].vertical_rate_fps == e.own.commands[k + 1].vertical_rate_fps {
                assert_eq!(e.own.commands[k].accel_fps2, 0.0, "{index} second {k}");
            }
        }
        turning += usize::from(ext.iter().any(|c| c.turn_rate_radps != 0.0));
        changing += usize::from(
            ext.windows(2)
                .any(|w| w[0].vertical_rate_fps != w[1].vertical_rate_fps),
        );
        // Reproducible: the same (seed, index) is the same encounter.
        assert_eq!(e, encounter(&g, index));
    }
    // LLCEM aircraft turn and change vertical rate: in 110 s of the model's dynamics many do.
    assert!(turning > 60 && changing > 30, "{turning} {changing}");
}

#[test]
fn rotorcraft_sets_put_tca_where_asked() {
    let locator = ModelLocator {
        search_dirs: casx_testutil::encounter_model_dir().into_iter().collect(),
        cache_dir: std::env::temp_dir().join("casx-lead-test-no-cache"),
        base_url: String::new(),
        allow_download: false,
    };
    let mut models = vec!["hovering"];
    if casx_testutil::encounter_model_dir().is_some() {
        models.push("opsuit");
    }
    for model in models {
        for tca in [40usize, 200] {
            let params = [("tca_s".to_string(), tca.to_string())];
            let (g, _) = generator_for(model, &params, &locator).unwrap();
            assert_eq!(g.describe().parameters["tca_s"], serde_json::json!(tca));
            for index in 0..50 {
                let e = g.generate(3, index, &mut SampleStats::default());
                assert_eq!(e.nominal.tca_s, tca as f64, "{model}");
                let n = e.own.commands.len().min(e.intruder.commands.len());
                assert!(n >= tca + 10, "{model}: {n} s of track for TCA {tca}");
            }
        }
    }
    // The model's window is the shortest LLCEM lead.
    assert_eq!(LLCEM_TCA_S, 40);
    assert!(LlcemLead::new(39, Extension::Straight).is_err());
}
