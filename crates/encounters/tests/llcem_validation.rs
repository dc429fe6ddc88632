//! Rebuilds the 50 MIT LL LLCEM encounters of `sisles-llcem-validation/` from their initial
//! samples and per-second commands, and compares both aircraft's positions and altitudes over
//! t = 0..50 s with LL's recorded trajectories.
//!
//! LL's frame has x = north, y = east and clockwise headings; with aircraft 1 heading north at TCA
//! there, the same physical encounter in casx's frame (aircraft 1 heading +x at TCA,
//! counter-clockwise angles) has coordinates (x_LL, -y_LL).

use casx_encounters::units::FT_PER_NM;
use casx_encounters::{LlcemDraw, ModelRates, SampleStats, construct};

struct LlEncounter {
    draw: LlcemDraw,
    /// Per aircraft, per second t = 0..=50: (x, y) in casx's frame, h.
    tracks: [Vec<(f64, f64, f64)>; 2],
}

fn read_rows(text: &str) -> Vec<Vec<String>> {
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split_whitespace().map(str::to_string).collect())
        .collect()
}

fn load() -> Option<Vec<LlEncounter>> {
    let dir = casx_testutil::shared_path("data/encounter-models/sisles-llcem-validation")?;
    let enc = read_rows(&std::fs::read_to_string(dir.join("cor_enc.txt")).unwrap());
    let ac: Vec<Vec<Vec<String>>> = ["cor_ac1.txt", "cor_ac2.txt"]
        .iter()
        .map(|f| read_rows(&std::fs::read_to_string(dir.join(f)).unwrap()))
        .collect();
    assert_eq!(enc.len(), 50);
    let num = |s: &str| s.parse::<f64>().unwrap();
    let mut out = Vec::new();
    for row in &enc {
        let id = &row[0];
        let mut rates: [Vec<ModelRates>; 2] = [Vec::new(), Vec::new()];
        let mut tracks: [Vec<(f64, f64, f64)>; 2] = [Vec::new(), Vec::new()];
        for a in 0..2 {
            let rows: Vec<&Vec<String>> = ac[a].iter().filter(|r| &r[0] == id).collect();
            assert_eq!(rows.len(), 51, "encounter {id}");
            for (t, r) in rows.iter().enumerate() {
                assert_eq!(num(&r[1]) as usize, t);
                if t < 50 {
                    rates[a].push(ModelRates {
                        hdot_fpm: num(&r[2]),
                        psidot_degps: num(&r[3]),
                        vdot_ktps: num(&r[4]),
                    });
                }
                tracks[a].push((num(&r[6]), -num(&r[7]), num(&r[8])));
            }
        }
        let vmd = num(&row[16]);
        out.push(LlEncounter {
            draw: LlcemDraw {
                chi: num(&row[3]) as u8,
                beta_deg: num(&row[4]),
                airspeed_kt: [num(&row[7]), num(&row[8])],
                hmd_ft: num(&row[15]) * FT_PER_NM,
                vmd_ft: vmd,
                lower_altitude_ft: num(&row[17]) - vmd,
                rates,
            },
            tracks,
        });
    }
    Some(out)
}

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

#[test]
fn rebuilt_llcem_encounters_match_lincoln_laboratory_trajectories() {
    let Some(encounters) = load() else { return };
    let mut horizontal = Vec::new();
    let mut vertical = Vec::new();
    let mut tca_position = 0.0f64;
    let mut hmd_error = 0.0f64;
    let mut vmd_error = 0.0f64;
    let mut clamped = Vec::new();
    for (n, e) in encounters.iter().enumerate() {
        let mut stats = SampleStats::default();
        let (own, intruder, nominal) = construct(&e.draw, 40, &mut stats);
        if stats.speed_clamps > 0 {
            // LL lets the speed fall below the model's 50 kt (encounter 12 reaches 38 kt); casx
            // holds it at the fixed-wing envelope, so these tracks differ by design.
            clamped.push(n + 1);
            continue;
        }
        assert_eq!(own.commands.len(), 50);
        let flown = [own.states(), intruder.states()];
        for a in 0..2 {
            for (t, (s, ll)) in flown[a].iter().zip(&e.tracks[a]).enumerate() {
                let dh = (s.x_ft - ll.0).hypot(s.y_ft - ll.1);
                horizontal.push(dh);
                vertical.push((s.h_ft - ll.2).abs());
                if t == 40 {
                    tca_position = tca_position.max(dh);
                }
            }
        }
        let (a, b) = (&e.tracks[0][40], &e.tracks[1][40]);
        let ll_hmd = (b.0 - a.0).hypot(b.1 - a.1);
        hmd_error = hmd_error.max((nominal.hmd_ft - ll_hmd).abs());
        vmd_error = vmd_error.max((nominal.vmd_ft - (a.2 - b.2).abs()).abs());
        // Aircraft 2 is the lower one and LL puts it in its layer; at TCA our h2 = h - vmd, which
        // matches LL's recorded h2 to the ~1 ft by which LL's own vmd and altitudes disagree.
        let h2_error = (flown[1][40].h_ft - e.tracks[1][40].2).abs();
        assert!(h2_error < 1.5, "encounter {}: {h2_error}", n + 1);
    }
    let median = percentile(horizontal.clone(), 0.5);
    let p95 = percentile(horizontal.clone(), 0.95);
    let worst = percentile(horizontal, 1.0);
    let worst_v = percentile(vertical.clone(), 1.0);
    let median_v = percentile(vertical, 0.5);
    eprintln!("encounters with a speed held at the envelope (excluded): {clamped:?}");
    assert!(clamped.len() <= 2, "{clamped:?}");
    eprintln!(
        "LL validation ({} encounters x 2 aircraft x 51 s): horizontal error median {median:.1} ft, \
         95% {p95:.1} ft, worst {worst:.1} ft; altitude error median {median_v:.2} ft, worst {worst_v:.1} ft; \
         at TCA: position {tca_position:.1} ft, hmd {hmd_error:.2} ft, vmd {vmd_error:.3} ft",
        50 - clamped.len()
    );
    // Tolerances: at TCA the construction places both aircraft (LL's aircraft 1 sits within 21 ft
    // of the origin). Away from TCA LL's
    // headings follow the turn-rate command with a lag that neither 1 s Euler steps nor the exact
    // arc model: FORMULATION reports a median 58 ft and worst 666 ft for Euler.
    assert!(tca_position < 21.0, "{tca_position}");
    // Our hmd equals the sample's by construction; LL's two recorded aircraft are up to ~11 ft
    // off it (its aircraft 1 is up to ~16 ft off the origin at TCA).
    assert!(hmd_error < 12.0, "{hmd_error}");
    assert!(vmd_error < 1.5, "{vmd_error}");
    // Measured: median 3.5 ft, 95% 83 ft, worst 347 ft (the exact-arc integrator follows LL
    // much more closely than 1 s Euler steps, median 58 ft).
    assert!(median < 10.0, "{median}");
    assert!(worst < 500.0, "{worst}");
    // Vertical: the dynamics model ramps to a new vertical rate at g/2 where LL jumps instantly,
    // which costs at most (dh_dot)^2 / (2 g/2) per change (about 35 ft for 2000 ft/min).
    assert!(worst_v < 50.0, "{worst_v}");
}
