//! Geometry sets for diagnosis: head-on, overtake and crossing encounters between two straight,
//! constant-speed aircraft at chosen CPA offsets (co-altitude head-ons with hmd = vmd = 0 are the
//! study's known-answer cases).

use std::collections::BTreeMap;

use casx_dynamics::{AircraftKind, AircraftState, Command};
use rand::Rng;

use crate::bayes::SampleStats;
use crate::encounter::{Encounter, EncounterTrack, NominalGeometry};
use crate::error::{EncounterError, Result};
use crate::generate::{EncounterGenerator, SetDescription};
use crate::rng::{stream_rng, tags};
use crate::units::{FPS_PER_FPM, FPS_PER_KT, wrap_pi};

/// The kind of geometry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeometryKind {
    /// Intruder heading opposite to the ownship (relative heading 180 deg).
    HeadOn,
    /// Intruder on the same heading, overtaking the ownship from behind (intruder faster).
    Overtake,
    /// Intruder crossing at `crossing_deg` (default 90: heading north while the ownship heads east).
    Crossing,
}

impl GeometryKind {
    /// The CLI/model name (`headon`, `overtake`, `crossing`).
    pub fn name(self) -> &'static str {
        match self {
            GeometryKind::HeadOn => "headon",
            GeometryKind::Overtake => "overtake",
            GeometryKind::Crossing => "crossing",
        }
    }
}

/// A parameter: fixed, or drawn uniformly per encounter from a range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamValue {
    /// The same value for every encounter.
    Fixed(f64),
    /// Uniform on `[lo, hi]` per encounter.
    Uniform(f64, f64),
}

impl ParamValue {
    fn parse(name: &str, text: &str) -> Result<Self> {
        let bad = || EncounterError::InvalidParameter {
            name: name.to_string(),
            value: text.to_string(),
            expected: "a number or a range `lo..hi`".to_string(),
        };
        if let Some((lo, hi)) = text.split_once("..") {
            let lo: f64 = lo.trim().parse().map_err(|_| bad())?;
            let hi: f64 = hi.trim().parse().map_err(|_| bad())?;
            if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                return Err(bad());
            }
            Ok(ParamValue::Uniform(lo, hi))
        } else {
            let v: f64 = text.trim().parse().map_err(|_| bad())?;
            if !v.is_finite() {
                return Err(bad());
            }
            Ok(ParamValue::Fixed(v))
        }
    }

    /// The smallest and largest value it can take.
    fn bounds(self) -> (f64, f64) {
        match self {
            ParamValue::Fixed(v) => (v, v),
            ParamValue::Uniform(lo, hi) => (lo, hi),
        }
    }

    fn draw<R: Rng + ?Sized>(self, rng: &mut R) -> f64 {
        match self {
            ParamValue::Fixed(v) => v,
            ParamValue::Uniform(lo, hi) => lo + (hi - lo) * rng.random::<f64>(),
        }
    }

    fn describe(self) -> serde_json::Value {
        match self {
            ParamValue::Fixed(v) => serde_json::json!(v),
            ParamValue::Uniform(lo, hi) => serde_json::json!(format!("{lo}..{hi}")),
        }
    }
}

/// Parameter names of the geometry sets, their defaults and meaning.
pub const GEOMETRY_PARAMETERS: [(&str, &str); 10] = [
    (
        "own_speed_kt",
        "ownship ground speed (default 150 kt; overtake 100; 0..600)",
    ),
    (
        "intruder_speed_kt",
        "intruder ground speed (default 150 kt; overtake 200; 0..600)",
    ),
    (
        "hmd_ft",
        "horizontal miss distance at CPA, positive = intruder on the left of the relative motion, negative = on the right (default 0; +-60761, 10 NM)",
    ),
    (
        "vmd_ft",
        "intruder altitude minus ownship altitude at CPA (default 0; +-20000)",
    ),
    (
        "tca_s",
        "time of closest approach (default 40 s, at most 600)",
    ),
    (
        "duration_s",
        "track length (default tca_s + 20 s; at least tca_s + 10, at most 1200)",
    ),
    (
        "altitude_ft",
        "ownship altitude at CPA (default 5000 ft; 0..60000)",
    ),
    (
        "crossing_deg",
        "intruder heading relative to the ownship, counter-clockwise (crossing only, default 90; -360..360)",
    ),
    (
        "own_vertical_rate_fpm",
        "ownship vertical rate (default 0; +-6000)",
    ),
    (
        "intruder_vertical_rate_fpm",
        "intruder vertical rate (default 0; +-6000)",
    ),
];

/// The longest track a geometry set flies (s): [`crate::lead::MAX_TCA_S`] before TCA and as
/// long again after it. Each second is a command in the set file and in memory.
pub const MAX_DURATION_S: f64 = 2.0 * crate::lead::MAX_TCA_S as f64;

/// The range every geometry parameter but `tca_s` and `duration_s` must lie in (both ends of
/// a range `lo..hi`), with why. The tracks are flown with the fixed-wing performance model,
/// which keeps a speed it starts outside its envelope but never reaches a vertical rate beyond
/// its own, so speeds and rates beyond it would not be the encounter asked for.
pub const GEOMETRY_RANGES: [(&str, f64, f64, &str); 8] = [
    (
        "own_speed_kt",
        0.0,
        600.0,
        "the fixed-wing envelope's top speed is 600 kt",
    ),
    (
        "intruder_speed_kt",
        0.0,
        600.0,
        "the fixed-wing envelope's top speed is 600 kt",
    ),
    (
        "hmd_ft",
        -60_761.0,
        60_761.0,
        "signed (the sign is the side), at most 10 NM",
    ),
    (
        "vmd_ft",
        -20_000.0,
        20_000.0,
        "signed (intruder above: positive), at most 20,000 ft",
    ),
    ("altitude_ft", 0.0, 60_000.0, "ground level to 60,000 ft"),
    ("crossing_deg", -360.0, 360.0, "an angle in degrees"),
    (
        "own_vertical_rate_fpm",
        -6_000.0,
        6_000.0,
        "the fixed-wing envelope's vertical rates end at 6,000 ft/min",
    ),
    (
        "intruder_vertical_rate_fpm",
        -6_000.0,
        6_000.0,
        "the fixed-wing envelope's vertical rates end at 6,000 ft/min",
    ),
];

/// Generator of head-on, overtake and crossing sets.
#[derive(Debug, Clone)]
pub struct GeometryGenerator {
    kind: GeometryKind,
    params: BTreeMap<&'static str, ParamValue>,
}

impl GeometryGenerator {
    /// A generator with the defaults overridden by `overrides` (`name`, `value` text, see
    /// [`GEOMETRY_PARAMETERS`]).
    pub fn new(kind: GeometryKind, overrides: &[(String, String)]) -> Result<Self> {
        let (own, intruder) = match kind {
            GeometryKind::Overtake => (100.0, 200.0),
            _ => (150.0, 150.0),
        };
        let mut params: BTreeMap<&'static str, ParamValue> = BTreeMap::from([
            ("own_speed_kt", ParamValue::Fixed(own)),
            ("intruder_speed_kt", ParamValue::Fixed(intruder)),
            ("hmd_ft", ParamValue::Fixed(0.0)),
            ("vmd_ft", ParamValue::Fixed(0.0)),
            ("tca_s", ParamValue::Fixed(40.0)),
            ("duration_s", ParamValue::Fixed(60.0)),
            ("altitude_ft", ParamValue::Fixed(5000.0)),
            ("crossing_deg", ParamValue::Fixed(90.0)),
            ("own_vertical_rate_fpm", ParamValue::Fixed(0.0)),
            ("intruder_vertical_rate_fpm", ParamValue::Fixed(0.0)),
        ]);
        for (name, text) in overrides {
            let Some((&key, _)) = params.iter().find(|(k, _)| **k == name.as_str()) else {
                return Err(EncounterError::InvalidParameter {
                    name: name.clone(),
                    value: text.clone(),
                    expected: format!(
                        "one of {}",
                        GEOMETRY_PARAMETERS
                            .iter()
                            .map(|p| p.0)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
            };
            params.insert(key, ParamValue::parse(name, text)?);
        }
        for &(name, lo, hi, why) in GEOMETRY_RANGES.iter() {
            let (a, b) = params[name].bounds();
            if !(a >= lo && b <= hi) {
                return Err(EncounterError::InvalidParameter {
                    name: name.to_string(),
                    value: params[name].describe().to_string(),
                    expected: format!("a value within {lo}..{hi} (a range's both ends): {why}"),
                });
            }
        }
        // The lead time: a positive time of at most MAX_TCA_S (a range's both ends), and tracks
        // that go on at least MIN_POST_TCA_S past the latest TCA.
        let (tca_lo, tca_hi) = params["tca_s"].bounds();
        let max = crate::lead::MAX_TCA_S as f64;
        if !(tca_lo > 0.0 && tca_hi <= max) {
            return Err(EncounterError::InvalidParameter {
                name: "tca_s".into(),
                value: params["tca_s"].describe().to_string(),
                expected: format!("seconds in (0, {max}] (a range's both ends)"),
            });
        }
        let min_duration = tca_hi + crate::lead::MIN_POST_TCA_S as f64;
        if !overrides.iter().any(|(name, _)| name == "duration_s") {
            params.insert("duration_s", ParamValue::Fixed((tca_hi + 20.0).ceil()));
        }
        let (duration_lo, duration_hi) = params["duration_s"].bounds();
        if duration_hi > MAX_DURATION_S {
            return Err(EncounterError::InvalidParameter {
                name: "duration_s".into(),
                value: params["duration_s"].describe().to_string(),
                expected: format!(
                    "at most {MAX_DURATION_S} s (the longest lead time, {} s, and as long again after TCA)",
                    crate::lead::MAX_TCA_S
                ),
            });
        }
        if duration_lo < min_duration {
            return Err(EncounterError::InvalidParameter {
                name: "duration_s".into(),
                value: params["duration_s"].describe().to_string(),
                expected: format!(
                    "at least tca_s + {} = {min_duration} s (the tracks go on past TCA)",
                    crate::lead::MIN_POST_TCA_S
                ),
            });
        }
        Ok(Self { kind, params })
    }
}

/// The per-encounter variables of geometry sets.
pub const GEOMETRY_VARIABLE_NAMES: [&str; 6] = [
    "own_speed_kt",
    "intruder_speed_kt",
    "hmd_ft",
    "vmd_ft",
    "rel_heading_deg",
    "tca_s",
];

/// Two straight constant-velocity tracks meeting at `tca_s`: the ownship at (0, 0, `altitude`)
/// heading east at TCA, the intruder with relative heading `rel_heading_rad` at `hmd` from it
/// perpendicular to the relative velocity (on its left for positive `hmd`) and `vmd` above it.
pub fn straight_encounter(
    own_speed_fps: f64,
    intruder_speed_fps: f64,
    rel_heading_rad: f64,
    hmd_ft: f64,
    vmd_ft: f64,
    tca_s: f64,
    duration_s: usize,
    altitude_ft: f64,
    vertical_rates_fps: (f64, f64),
) -> (EncounterTrack, EncounterTrack, NominalGeometry) {
    let psi = wrap_pi(rel_heading_rad);
    let (vr_x, vr_y) = (
        intruder_speed_fps * psi.cos() - own_speed_fps,
        intruder_speed_fps * psi.sin(),
    );
    let norm = vr_x.hypot(vr_y);
    // Unit normal to the relative velocity, pointing left of it (or +y when there is none).
    let (nx, ny) = if norm > 1e-9 {
        (-vr_y / norm, vr_x / norm)
    } else {
        (0.0, 1.0)
    };
    let at_tca = |x: f64, y: f64, h: f64, v: f64, heading: f64, vs: f64| AircraftState {
        x_ft: x - v * heading.cos() * tca_s,
        y_ft: y - v * heading.sin() * tca_s,
        h_ft: h - vs * tca_s,
        ground_speed_fps: v,
        heading_rad: heading,
        vertical_rate_fps: vs,
    };
    let own = EncounterTrack {
        kind: AircraftKind::FixedWing,
        initial: at_tca(
            0.0,
            0.0,
            altitude_ft,
            own_speed_fps,
            0.0,
            vertical_rates_fps.0,
        ),
        commands: vec![
            Command {
                vertical_rate_fps: vertical_rates_fps.0,
                ..Default::default()
            };
            duration_s
        ],
    };
    let intruder = EncounterTrack {
        kind: AircraftKind::FixedWing,
        initial: at_tca(
            hmd_ft * nx,
            hmd_ft * ny,
            altitude_ft + vmd_ft,
            intruder_speed_fps,
            psi,
            vertical_rates_fps.1,
        ),
        commands: vec![
            Command {
                vertical_rate_fps: vertical_rates_fps.1,
                ..Default::default()
            };
            duration_s
        ],
    };
    let nominal = NominalGeometry {
        hmd_ft: hmd_ft.abs(),
        vmd_ft: vmd_ft.abs(),
        tca_s,
        rel_heading_rad: psi,
    };
    (own, intruder, nominal)
}

impl EncounterGenerator for GeometryGenerator {
    fn describe(&self) -> SetDescription {
        SetDescription {
            model: self.kind.name().to_string(),
            parameters: self
                .params
                .iter()
                .map(|(k, v)| (k.to_string(), v.describe()))
                .collect(),
            variable_names: GEOMETRY_VARIABLE_NAMES
                .iter()
                .map(|s| s.to_string())
                .collect(),
        }
    }

    fn generate(&self, master_seed: u64, index: u64, _stats: &mut SampleStats) -> Encounter {
        let mut rng = stream_rng(master_seed, index, tags::GEOMETRY);
        let mut p = |name: &str| self.params[name].draw(&mut rng);
        let own_kt = p("own_speed_kt");
        let intruder_kt = p("intruder_speed_kt");
        let hmd = p("hmd_ft");
        let vmd = p("vmd_ft");
        let tca = p("tca_s");
        let duration = p("duration_s").round().max(1.0) as usize;
        let altitude = p("altitude_ft");
        let crossing = p("crossing_deg");
        let rates = (
            p("own_vertical_rate_fpm") * FPS_PER_FPM,
            p("intruder_vertical_rate_fpm") * FPS_PER_FPM,
        );
        let rel = match self.kind {
            GeometryKind::HeadOn => std::f64::consts::PI,
            GeometryKind::Overtake => 0.0,
            GeometryKind::Crossing => crossing.to_radians(),
        };
        let (own, intruder, nominal) = straight_encounter(
            own_kt * FPS_PER_KT,
            intruder_kt * FPS_PER_KT,
            rel,
            hmd,
            vmd,
            tca,
            duration,
            altitude,
            rates,
        );
        Encounter {
            id: index,
            weight: 1.0,
            own,
            intruder,
            variables: vec![
                own_kt,
                intruder_kt,
                hmd,
                vmd,
                nominal.rel_heading_rad.to_degrees(),
                tca,
            ],
            nominal,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn co_altitude_head_on_collides_at_tca() {
        let g = GeometryGenerator::new(GeometryKind::HeadOn, &[]).unwrap();
        let e = g.generate(1, 0, &mut SampleStats::default());
        // 150 kt each, closing at 300 kt = 506.34 ft/s: they start 40 s * 506.34 = 20254 ft apart.
        let d0 = (e.intruder.initial.x_ft - e.own.initial.x_ft)
            .hypot(e.intruder.initial.y_ft - e.own.initial.y_ft);
        assert!((d0 - 40.0 * 300.0 * FPS_PER_KT).abs() < 1e-6, "{d0}");
        let (a, b) = (e.own.states()[40], e.intruder.states()[40]);
        assert!(
            (a.x_ft - b.x_ft).abs() < 1e-6 && (a.y_ft - b.y_ft).abs() < 1e-6 && a.h_ft == b.h_ft
        );
        assert_eq!(e.own.commands.len(), 60);
    }

    #[test]
    fn crossing_and_overtake_offsets_are_at_cpa() {
        for (kind, overrides) in [
            (
                GeometryKind::Crossing,
                vec![
                    ("hmd_ft".to_string(), "1000".to_string()),
                    ("vmd_ft".into(), "-200".into()),
                ],
            ),
            (
                GeometryKind::Overtake,
                vec![("hmd_ft".to_string(), "300".to_string())],
            ),
        ] {
            let g = GeometryGenerator::new(kind, &overrides).unwrap();
            let e = g.generate(1, 5, &mut SampleStats::default());
            let (s1, s2) = (e.own.states(), e.intruder.states());
            // The closest approach over the track is at t = 40 s with the requested offsets.
            let d: Vec<f64> = s1
                .iter()
                .zip(&s2)
                .map(|(a, b)| (a.x_ft - b.x_ft).hypot(a.y_ft - b.y_ft))
                .collect();
            let t_min = d
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(b.1))
                .unwrap()
                .0;
            assert_eq!(t_min, 40, "{kind:?}");
            assert!((d[40] - e.nominal.hmd_ft).abs() < 1e-6);
            assert!(
                (s2[40].h_ft
                    - s1[40].h_ft
                    - (e.nominal.vmd_ft
                        * if kind == GeometryKind::Crossing {
                            -1.0
                        } else {
                            1.0
                        }))
                .abs()
                    < 1e-9
            );
        }
    }

    #[test]
    fn ranges_and_bad_parameters() {
        let g = GeometryGenerator::new(GeometryKind::HeadOn, &[("hmd_ft".into(), "0..500".into())])
            .unwrap();
        let hmds: Vec<f64> = (0..50)
            .map(|i| g.generate(3, i, &mut SampleStats::default()).nominal.hmd_ft)
            .collect();
        assert!(hmds.iter().all(|&h| (0.0..=500.0).contains(&h)) && hmds[0] != hmds[1]);
        let err = GeometryGenerator::new(GeometryKind::HeadOn, &[("hdm_ft".into(), "1".into())])
            .unwrap_err();
        assert!(
            err.to_string()
                .contains("parameter `hdm_ft` = 1: expected one of own_speed_kt"),
            "{err}"
        );
        let err = GeometryGenerator::new(GeometryKind::HeadOn, &[("hmd_ft".into(), "5..1".into())])
            .unwrap_err();
        assert!(err.to_string().contains("a number or a range"), "{err}");
    }

    #[test]
    fn absurd_values_are_refused_by_name_with_the_range() {
        let refuse = |name: &str, value: &str, expected: &str| {
            let err = GeometryGenerator::new(
                GeometryKind::HeadOn,
                &[(name.to_string(), value.to_string())],
            )
            .unwrap_err()
            .to_string();
            assert!(
                err.contains(&format!("parameter `{name}`")) && err.contains(expected),
                "{name}={value}: {err}"
            );
        };
        refuse("own_speed_kt", "100000", "within 0..600");
        refuse("intruder_speed_kt", "-1", "within 0..600");
        refuse("intruder_speed_kt", "100..700", "within 0..600");
        refuse("altitude_ft", "-100000", "within 0..60000");
        refuse("hmd_ft", "1e6", "within -60761..60761");
        refuse("vmd_ft", "-1e9", "within -20000..20000");
        refuse("crossing_deg", "1000", "within -360..360");
        refuse("own_vertical_rate_fpm", "9000", "within -6000..6000");
        refuse("duration_s", "1e9", "at most 1200 s");
        refuse("duration_s", "100..5000", "at most 1200 s");
        refuse("tca_s", "1e9", "(0, 600]");
        refuse("hmd_ft", "inf", "a number or a range");
        // A negative hmd is the intruder on the right of the relative motion, as documented.
        let right =
            GeometryGenerator::new(GeometryKind::HeadOn, &[("hmd_ft".into(), "-100".into())])
                .unwrap()
                .generate(1, 0, &mut SampleStats::default());
        let left = GeometryGenerator::new(GeometryKind::HeadOn, &[("hmd_ft".into(), "100".into())])
            .unwrap()
            .generate(1, 0, &mut SampleStats::default());
        assert_eq!(right.nominal.hmd_ft, 100.0);
        assert!((right.intruder.initial.y_ft + left.intruder.initial.y_ft).abs() < 1e-9);
        assert!(right.intruder.initial.y_ft.abs() > 99.0);
        // The largest accepted track is bounded: 1200 commands.
        let longest = GeometryGenerator::new(
            GeometryKind::HeadOn,
            &[
                ("tca_s".into(), "600".into()),
                ("duration_s".into(), "1200".into()),
            ],
        )
        .unwrap()
        .generate(1, 0, &mut SampleStats::default());
        assert_eq!(longest.own.commands.len(), 1200);
    }
}
