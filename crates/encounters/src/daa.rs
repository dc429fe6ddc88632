//! Import of NASA DAIDALUS `.daa` / `.xyz` scenario files (`daidalus-scenarios/FORMAT.md`): one
//! encounter per traffic aircraft against the ownship (the first aircraft named in the file).
//!
//! Geodetic positions are projected onto a local flat-earth east/north frame about the ownship's
//! first position (WGS-84 radii of curvature at the mid latitude). Each aircraft's recorded 1 Hz states become
//! an initial state and per-second commands (speed change, heading change, altitude change per
//! second), flown again with the dynamics crate's integrator.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use casx_dynamics::{AircraftKind, AircraftState, Command};

use crate::bayes::SampleStats;
use crate::encounter::{Encounter, EncounterTrack, NominalGeometry};
use crate::error::{EncounterError, Result};
use crate::generate::{EncounterGenerator, SetDescription};
use crate::units::{FPS_PER_FPM, FPS_PER_KT, FT_PER_NM, wrap_pi};

/// WGS-84 semi-major axis (ft) and first eccentricity squared.
const WGS84_A_FT: f64 = 6_378_137.0 / 0.3048;
const WGS84_E2: f64 = 6.694_379_990_14e-3;

/// Local (east, north) in ft of `(lat, lon)` (deg) about `(lat0, lon0)`, with the WGS-84
/// meridional and prime-vertical radii of curvature at the midpoint latitude. The longitude
/// difference is taken the short way round (a scenario across the antimeridian stays local).
fn project(lat0: f64, lon0: f64, lat: f64, lon: f64) -> (f64, f64) {
    let phi = (0.5 * (lat0 + lat)).to_radians();
    let w = 1.0 - WGS84_E2 * phi.sin().powi(2);
    let meridional = WGS84_A_FT * (1.0 - WGS84_E2) / w.powf(1.5);
    let prime_vertical = WGS84_A_FT / w.sqrt();
    let dlon = lon - lon0;
    let dlon = if dlon > 180.0 {
        dlon - 360.0
    } else if dlon < -180.0 {
        dlon + 360.0
    } else {
        dlon
    };
    (
        prime_vertical * phi.cos() * dlon.to_radians(),
        meridional * (lat - lat0).to_radians(),
    )
}

/// The physical ranges a scenario's values must lie in (casx units: deg, ft, ft/s, s). They are
/// far outside anything an aircraft of the encounter models does, so a value beyond them is a
/// damaged or mis-labelled file (a unit line that says `[ft]` for metres is not caught), not
/// an aircraft.
pub mod limits {
    use crate::units::{FPS_PER_FPM, FPS_PER_KT, FT_PER_NM};

    /// Latitude (deg).
    pub const LATITUDE_DEG: f64 = 90.0;
    /// Longitude (deg).
    pub const LONGITUDE_DEG: f64 = 180.0;
    /// Lowest altitude (ft): below the Dead Sea shore (-1,412 ft).
    pub const MIN_ALTITUDE_FT: f64 = -2_000.0;
    /// Highest altitude (ft): above every aircraft the encounter models describe.
    pub const MAX_ALTITUDE_FT: f64 = 100_000.0;
    /// Largest |east| or |north| of a Euclidean (`sx`, `sy`) position (ft): half the
    /// circumference of the earth (10,800 NM).
    pub const MAX_LOCAL_POSITION_FT: f64 = 10_800.0 * FT_PER_NM;
    /// Largest |track angle| (deg).
    pub const TRACK_DEG: f64 = 360.0;
    /// Largest ground speed (ft/s): 2,000 kt, over Mach 3 (the fixed-wing envelope ends at 600).
    pub const MAX_SPEED_FPS: f64 = 2_000.0 * FPS_PER_KT;
    /// Largest |vertical rate| (ft/s): 30,000 ft/min (LLCEM's rates end at 5,000 ft/min).
    pub const MAX_VERTICAL_RATE_FPS: f64 = 30_000.0 * FPS_PER_FPM;
    /// Largest |time| (s): 1e10 s (epoch seconds up to the year 2286), where f64 still holds
    /// a time to a millionth of a second.
    pub const MAX_TIME_S: f64 = 1e10;
}

/// The range of a column's values (casx units) and how to say it, by column role.
fn column_range(column: &str) -> Option<(f64, f64, &'static str)> {
    use limits::*;
    Some(match column {
        "lat" => (-LATITUDE_DEG, LATITUDE_DEG, "a latitude within -90..90 deg"),
        "lon" => (
            -LONGITUDE_DEG,
            LONGITUDE_DEG,
            "a longitude within -180..180 deg",
        ),
        "alt" | "sz" => (
            MIN_ALTITUDE_FT,
            MAX_ALTITUDE_FT,
            "an altitude within -2,000..100,000 ft",
        ),
        "sx" | "sy" => (
            -MAX_LOCAL_POSITION_FT,
            MAX_LOCAL_POSITION_FT,
            "a position within +-10,800 nmi",
        ),
        "trk" => (-TRACK_DEG, TRACK_DEG, "a track angle within -360..360 deg"),
        "gs" => (0.0, MAX_SPEED_FPS, "a ground speed within 0..2,000 kt"),
        "vx" | "vy" => (
            -MAX_SPEED_FPS,
            MAX_SPEED_FPS,
            "a velocity component within +-2,000 kt",
        ),
        "vs" | "vz" => (
            -MAX_VERTICAL_RATE_FPS,
            MAX_VERTICAL_RATE_FPS,
            "a vertical rate within +-30,000 ft/min",
        ),
        "time" | "tm" | "st" => (-MAX_TIME_S, MAX_TIME_S, "a time within +-1e10 s"),
        _ => return None,
    })
}

/// One recorded state, in casx units and frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DaaState {
    /// Time (s).
    pub t_s: f64,
    /// The state (heading counter-clockwise from east).
    pub state: AircraftState,
}

/// A parsed scenario: aircraft in file order (the first is the ownship), each with its states in
/// time order.
#[derive(Debug, Clone, PartialEq)]
pub struct DaidalusScenario {
    /// The scenario file.
    pub file: PathBuf,
    /// (name, states) per aircraft, ownship first.
    pub aircraft: Vec<(String, Vec<DaaState>)>,
}

fn unit_factor(unit: &str) -> Option<f64> {
    let u = unit
        .trim()
        .trim_start_matches('[')
        .trim_end_matches(']')
        .to_ascii_lowercase();
    Some(match u.as_str() {
        "" | "none" | "unitless" | "unspecified" => 1.0,
        "deg" | "degree" | "degrees" => 1.0, // angles stay in degrees until converted
        "rad" => 180.0 / std::f64::consts::PI,
        "ft" => 1.0,
        "m" => 1.0 / 0.3048,
        "km" => 1000.0 / 0.3048,
        "nmi" | "nm" => FT_PER_NM,
        "knot" | "kn" | "kts" | "kt" => FPS_PER_KT,
        "fpm" | "ft/min" => FPS_PER_FPM,
        "m/s" | "mps" => 1.0 / 0.3048,
        "ft/s" | "fps" => 1.0,
        "nmi/s" => FT_PER_NM,
        "s" => 1.0,
        "ms" => 1e-3,
        "min" => 60.0,
        _ => return None,
    })
}

/// Default units per column role (FORMAT.md): deg, deg, ft; nmi, nmi, ft; deg, knot, fpm;
/// knot, knot, fpm; s.
fn default_unit(column: &str) -> &'static str {
    match column {
        "lat" | "lon" | "trk" => "deg",
        "sx" | "sy" => "nmi",
        "alt" | "sz" => "ft",
        "gs" | "vx" | "vy" => "knot",
        "vs" | "vz" => "fpm",
        _ => "none",
    }
}

fn split_fields(line: &str) -> Vec<&str> {
    line.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .collect()
}

impl DaidalusScenario {
    /// Reads and parses a scenario file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| EncounterError::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parses a scenario; `file` names it in errors.
    pub fn parse(text: &str, file: &Path) -> Result<Self> {
        let err = |line: usize, expected: String| EncounterError::Daidalus {
            file: file.to_path_buf(),
            line,
            expected,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim()))
            .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
            // `key = value` parameter lines (no commas) precede the table.
            .filter(|(_, l)| !l.contains('=') || l.contains(','))
            .peekable();
        let Some((header_line, header)) = lines.next() else {
            return Err(err(1, "a header line of column names".into()));
        };
        let columns: Vec<String> = split_fields(header)
            .iter()
            .map(|c| c.to_ascii_lowercase())
            .collect();
        let find = |names: &[&str]| columns.iter().position(|c| names.contains(&c.as_str()));
        let mut factors: Vec<f64> = columns
            .iter()
            .map(|c| unit_factor(default_unit(c)).unwrap_or(1.0))
            .collect();
        if let Some(&(units_line, units)) = lines.peek() {
            let fields = split_fields(units);
            let looks_like_units = fields.iter().all(|f| {
                f.starts_with('[')
                    || f.eq_ignore_ascii_case("unitless")
                    || f.eq_ignore_ascii_case("none")
            });
            if looks_like_units {
                if fields.len() != columns.len() {
                    return Err(err(
                        units_line,
                        format!(
                            "{} units (one per column), found {}",
                            columns.len(),
                            fields.len()
                        ),
                    ));
                }
                for (k, f) in fields.iter().enumerate() {
                    factors[k] = unit_factor(f).ok_or_else(|| {
                        err(
                            units_line,
                            format!("a known unit for column `{}`, found `{f}`", columns[k]),
                        )
                    })?;
                }
                lines.next();
            }
        }
        let name_col = find(&["name", "aircraft", "id"])
            .ok_or_else(|| err(header_line, "a NAME column".into()))?;
        let time_col = find(&["time", "tm", "st"])
            .ok_or_else(|| err(header_line, "a time column (time, tm or st)".into()))?;
        let geodetic = find(&["lat"]).is_some();
        let pos: Vec<usize> = if geodetic {
            vec!["lat", "lon", "alt"]
        } else {
            vec!["sx", "sy", "sz"]
        }
        .iter()
        .map(|n| find(&[n]).ok_or_else(|| err(header_line, format!("a `{n}` column"))))
        .collect::<Result<_>>()?;
        let polar = find(&["trk"]).is_some();
        let vel: Vec<usize> = if polar {
            vec!["trk", "gs", "vs"]
        } else {
            vec!["vx", "vy", "vz"]
        }
        .iter()
        .map(|n| find(&[n]).ok_or_else(|| err(header_line, format!("a `{n}` column"))))
        .collect::<Result<_>>()?;

        let mut order: Vec<String> = Vec::new();
        // Per aircraft: (time, values, line) in file order.
        type Row = (f64, [f64; 6], usize);
        let mut rows: BTreeMap<String, Vec<Row>> = BTreeMap::new();
        let mut last_name: Option<String> = None;
        for (number, line) in lines {
            let fields = split_fields(line);
            if fields.len() != columns.len() {
                return Err(err(
                    number,
                    format!("{} fields, found {}", columns.len(), fields.len()),
                ));
            }
            let name = if fields[name_col] == "\"" {
                last_name.clone().ok_or_else(|| {
                    err(
                        number,
                        format!(
                            "an aircraft name in column `{}` (`\"` repeats the name of the row above, and this is the first row)",
                            columns[name_col]
                        ),
                    )
                })?
            } else {
                fields[name_col].to_string()
            };
            last_name = Some(name.clone());
            let value = |k: usize| -> Result<f64> {
                let raw = fields[k].parse::<f64>().map_err(|_| {
                    err(
                        number,
                        format!("a number in column `{}`, found `{}`", columns[k], fields[k]),
                    )
                })?;
                let v = raw * factors[k];
                if !v.is_finite() {
                    return Err(err(
                        number,
                        format!(
                            "a finite number in column `{}`, found `{}`",
                            columns[k], fields[k]
                        ),
                    ));
                }
                if let Some((lo, hi, what)) = column_range(&columns[k])
                    && !(lo..=hi).contains(&v)
                {
                    return Err(err(
                        number,
                        format!("{what} in column `{}`, found `{}`", columns[k], fields[k]),
                    ));
                }
                Ok(v)
            };
            let t = value(time_col)?;
            let values = [
                value(pos[0])?,
                value(pos[1])?,
                value(pos[2])?,
                value(vel[0])?,
                value(vel[1])?,
                value(vel[2])?,
            ];
            if !polar && values[3].hypot(values[4]) > limits::MAX_SPEED_FPS {
                return Err(err(
                    number,
                    format!(
                        "a ground speed within 0..2,000 kt from columns `{}` and `{}`, found {:.1} kt",
                        columns[vel[0]],
                        columns[vel[1]],
                        values[3].hypot(values[4]) / FPS_PER_KT
                    ),
                ));
            }
            if !rows.contains_key(&name) {
                order.push(name.clone());
            }
            rows.entry(name).or_default().push((t, values, number));
        }
        // One row per aircraft and time: a second row for the same time contradicts the first.
        for (name, list) in rows.iter_mut() {
            list.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.2.cmp(&b.2)));
            if let Some(w) = list.windows(2).find(|w| w[0].0 == w[1].0) {
                return Err(err(
                    w[1].2,
                    format!(
                        "one row per aircraft and time, found a second row for `{name}` at t = {} s (the first is line {})",
                        w[1].0, w[0].2
                    ),
                ));
            }
        }
        if order.len() < 2 {
            return Err(err(
                header_line,
                format!(
                    "an ownship and at least one traffic aircraft, found {}",
                    order.len()
                ),
            ));
        }
        // Rows are sorted by time: the ownship's first is the origin.
        let origin = rows[&order[0]][0].1;
        let mut aircraft = Vec::new();
        for name in order {
            let list = &rows[&name];
            let states: Vec<DaaState> = list
                .iter()
                .map(|&(t, v, _)| {
                    let (x, y) = if geodetic {
                        project(origin[0], origin[1], v[0], v[1])
                    } else {
                        (v[0], v[1])
                    };
                    let (gs, heading) = if polar {
                        (
                            v[4],
                            wrap_pi(std::f64::consts::FRAC_PI_2 - v[3].to_radians()),
                        )
                    } else {
                        (v[3].hypot(v[4]), v[4].atan2(v[3]))
                    };
                    DaaState {
                        t_s: t,
                        state: AircraftState {
                            x_ft: x,
                            y_ft: y,
                            h_ft: v[2],
                            ground_speed_fps: gs,
                            heading_rad: heading,
                            vertical_rate_fps: v[5],
                        },
                    }
                })
                .collect();
            // Positions that jump further between rows than the speed and vertical-rate
            // limits allow contradict each other (a damaged row, or a unit line that is wrong).
            for (k, w) in states.windows(2).enumerate() {
                let dt = w[1].t_s - w[0].t_s;
                let (a, b) = (&w[0].state, &w[1].state);
                let speed = (b.x_ft - a.x_ft).hypot(b.y_ft - a.y_ft) / dt;
                let rate = (b.h_ft - a.h_ft).abs() / dt;
                if !(speed <= limits::MAX_SPEED_FPS && rate <= limits::MAX_VERTICAL_RATE_FPS) {
                    return Err(err(
                        list[k + 1].2,
                        format!(
                            "positions of `{name}` consistent with at most 2,000 kt and 30,000 ft/min since line {}, found {:.0} kt and {:.0} ft/min",
                            list[k].2,
                            speed / FPS_PER_KT,
                            rate / FPS_PER_FPM
                        ),
                    ));
                }
            }
            aircraft.push((name, states));
        }
        Ok(Self {
            file: file.to_path_buf(),
            aircraft,
        })
    }

    /// One encounter per traffic aircraft, over the seconds where both it and the ownship have
    /// states (which must be 1 s apart).
    pub fn encounters(&self) -> Result<Vec<Encounter>> {
        let (_, own_states) = &self.aircraft[0];
        let mut out = Vec::new();
        for (index, (name, states)) in self.aircraft.iter().enumerate().skip(1) {
            // Both lists are sorted by time (and hold one state per time).
            let common: Vec<(DaaState, DaaState)> = own_states
                .iter()
                .filter_map(|o| {
                    let k = states.partition_point(|s| s.t_s < o.t_s);
                    states.get(k).filter(|s| s.t_s == o.t_s).map(|s| (*o, *s))
                })
                .collect();
            if common.len() < 2 {
                return Err(EncounterError::Daidalus {
                    file: self.file.clone(),
                    line: 1,
                    expected: format!(
                        "at least 2 common times for the ownship and `{name}`, found {}",
                        common.len()
                    ),
                });
            }
            if let Some(w) = common
                .windows(2)
                .find(|w| (w[1].0.t_s - w[0].0.t_s - 1.0).abs() > 1e-6)
            {
                return Err(EncounterError::Daidalus {
                    file: self.file.clone(),
                    line: 1,
                    expected: format!(
                        "1 s between states of `{name}`, found {} s at t = {} s",
                        w[1].0.t_s - w[0].0.t_s,
                        w[0].0.t_s
                    ),
                });
            }
            let own = track_from(common.iter().map(|c| c.0.state));
            let intruder = track_from(common.iter().map(|c| c.1.state));
            let (s1, s2) = (own.states(), intruder.states());
            let (k, _) = s1
                .iter()
                .zip(&s2)
                .map(|(a, b)| (a.x_ft - b.x_ft).hypot(a.y_ft - b.y_ft))
                .enumerate()
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .expect("at least two states");
            let nominal = NominalGeometry {
                hmd_ft: (s1[k].x_ft - s2[k].x_ft).hypot(s1[k].y_ft - s2[k].y_ft),
                vmd_ft: (s1[k].h_ft - s2[k].h_ft).abs(),
                tca_s: k as f64,
                rel_heading_rad: wrap_pi(s2[k].heading_rad - s1[k].heading_rad),
            };
            out.push(Encounter {
                id: (index - 1) as u64,
                weight: 1.0,
                own,
                intruder,
                nominal,
                variables: vec![common[0].0.t_s],
            });
        }
        Ok(out)
    }
}

/// A track from 1 Hz recorded states: the first state, then per second the speed change, the
/// heading change and the altitude change (as the vertical rate).
fn track_from(states: impl Iterator<Item = AircraftState>) -> EncounterTrack {
    let states: Vec<AircraftState> = states.collect();
    let commands: Vec<Command> = states
        .windows(2)
        .map(|w| Command {
            accel_fps2: w[1].ground_speed_fps - w[0].ground_speed_fps,
            vertical_rate_fps: w[1].h_ft - w[0].h_ft,
            turn_rate_radps: wrap_pi(w[1].heading_rad - w[0].heading_rad),
        })
        .collect();
    let mut initial = states[0];
    initial.vertical_rate_fps = commands
        .first()
        .map_or(initial.vertical_rate_fps, |c| c.vertical_rate_fps);
    EncounterTrack {
        kind: AircraftKind::FixedWing,
        initial,
        commands,
    }
}

/// Generator over the encounters of a scenario file (`daa:FILE`): encounter i is the i-th
/// traffic aircraft; the seed is not used.
#[derive(Debug, Clone)]
pub struct DaidalusGenerator {
    file: PathBuf,
    encounters: Vec<Encounter>,
}

impl DaidalusGenerator {
    /// Reads a scenario file.
    pub fn from_file(path: &Path) -> Result<Self> {
        let scenario = DaidalusScenario::from_file(path)?;
        Ok(Self {
            file: path.to_path_buf(),
            encounters: scenario.encounters()?,
        })
    }

    /// The imported encounters.
    pub fn encounters(&self) -> &[Encounter] {
        &self.encounters
    }
}

impl EncounterGenerator for DaidalusGenerator {
    fn describe(&self) -> SetDescription {
        SetDescription {
            model: "daa".into(),
            parameters: BTreeMap::from([(
                "file".to_string(),
                serde_json::json!(self.file.display().to_string()),
            )]),
            variable_names: vec!["start_time_s".into()],
        }
    }

    fn generate(&self, _master_seed: u64, index: u64, _stats: &mut SampleStats) -> Encounter {
        let mut e = self.encounters[(index as usize) % self.encounters.len()].clone();
        e.id = index;
        e
    }

    fn fixed_count(&self) -> Option<u64> {
        Some(self.encounters.len() as u64)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const XYZ: &str = "# comment\nfiletype = history\nNAME sx sy sz trk gs vs time\n[none] [nmi] [nmi] [ft] [deg] [knot] [fpm] [s]\n\
Own, 0, 0, 1000, 90, 120, 0, 0\nTraffic, 1, 0.5, 1100, 270, 120, -60, 0\n\" , 0.9333333333, 0.5, 1099, 270, 120, -60, 1\n\
Own, 0.0333333333, 0, 1000, 90, 120, 0, 1\n";

    #[test]
    fn parses_units_frames_and_repeated_names() {
        let s = DaidalusScenario::parse(XYZ, Path::new("t.xyz")).unwrap();
        assert_eq!(s.aircraft.len(), 2);
        assert_eq!(s.aircraft[0].0, "Own");
        let own = s.aircraft[0].1[1].state;
        // 0.0333 nmi east = 202.5 ft; track 090 (east) = heading 0; 120 kt = 202.54 ft/s.
        assert!(
            (own.x_ft - 0.033_333_333_3 * FT_PER_NM).abs() < 1e-6 && own.heading_rad.abs() < 1e-12
        );
        assert!((own.ground_speed_fps - 120.0 * FPS_PER_KT).abs() < 1e-9);
        let traffic = s.aircraft[1].1[0].state;
        assert!((traffic.heading_rad.abs() - std::f64::consts::PI).abs() < 1e-12);
        assert!(
            (traffic.vertical_rate_fps + 1.0).abs() < 1e-12,
            "-60 fpm = -1 ft/s"
        );
        let e = s.encounters().unwrap();
        assert_eq!(e.len(), 1);
        assert_eq!(e[0].own.commands.len(), 1);
        assert!((e[0].intruder.commands[0].vertical_rate_fps + 1.0).abs() < 1e-9);
    }

    #[test]
    fn errors_name_the_line() {
        let bad = XYZ.replace("[knot]", "[furlong]");
        let err = DaidalusScenario::parse(&bad, Path::new("t.xyz"))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("t.xyz:4: DAIDALUS scenario: expected a known unit for column `gs`"),
            "{err}"
        );
        let bad = XYZ.replace(
            "Own, 0, 0, 1000, 90, 120, 0, 0",
            "Own, 0, 0, x, 90, 120, 0, 0",
        );
        let err = DaidalusScenario::parse(&bad, Path::new("t.xyz"))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("t.xyz:5:") && err.contains("column `sz`, found `x`"),
            "{err}"
        );
    }
}

#[cfg(test)]
mod hostile_input_tests {
    use super::*;

    /// A geodetic two-aircraft scenario (H1.daa's layout): ownship north at 200 kt, intruder
    /// south at 600 kt, three seconds.
    fn geodetic() -> String {
        let mut text = String::from(
            "NAME, lat, lon, alt, vx, vy, vz, time\nunitless, [deg], [deg], [ft], [knot], [knot], [fpm], [s]\n",
        );
        for t in 0..3 {
            let dlat = t as f64 * 200.0 * FPS_PER_KT / 364_000.0;
            text += &format!("Ownship, {}, -117.0, 17000, 0, 200, 0, {t}\n", 33.8 + dlat);
            text += &format!(
                "Intruder, {}, -117.0, 17000, 0, -600, 0, {t}\n",
                34.5 - 3.0 * dlat
            );
        }
        text
    }

    fn error(text: &str) -> String {
        match DaidalusScenario::parse(text, Path::new("s.daa")) {
            Ok(s) => panic!("accepted: {:?}", s.aircraft),
            Err(e) => e.to_string(),
        }
    }

    /// Replaces field `column` (0-based) of data row `row` (0-based, after the units line).
    fn with_field(row: usize, column: usize, value: &str) -> String {
        let text = geodetic();
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let mut fields: Vec<String> = lines[2 + row].split(", ").map(str::to_string).collect();
        fields[column] = value.to_string();
        lines[2 + row] = fields.join(", ");
        lines.join("\n") + "\n"
    }

    #[test]
    fn the_valid_scenario_parses() {
        let s = DaidalusScenario::parse(&geodetic(), Path::new("s.daa")).unwrap();
        assert_eq!(s.aircraft.len(), 2);
        assert_eq!(s.encounters().unwrap().len(), 1);
    }

    #[test]
    fn non_finite_numbers_are_refused_naming_line_and_column() {
        for (bad, column, name) in [
            ("NaN", 3, "alt"),
            ("nan", 1, "lat"),
            ("inf", 5, "vy"),
            ("-inf", 6, "vz"),
            ("1e400", 5, "vy"),
            ("-1e400", 2, "lon"),
            ("infinity", 7, "time"),
        ] {
            // Row 1 is the intruder's first row, line 4 of the file.
            let err = error(&with_field(1, column, bad));
            assert!(
                err.starts_with("s.daa:4: DAIDALUS scenario: expected a finite number in column")
                    && err.contains(&format!("`{name}`, found `{bad}`")),
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn physical_ranges_are_checked_naming_the_column_and_range() {
        for (bad, column, expected) in [
            (
                "95",
                1,
                "a latitude within -90..90 deg in column `lat`, found `95`",
            ),
            ("-90.5", 1, "a latitude within -90..90 deg"),
            ("181", 2, "a longitude within -180..180 deg in column `lon`"),
            (
                "-100000",
                3,
                "an altitude within -2,000..100,000 ft in column `alt`",
            ),
            ("150000", 3, "an altitude within -2,000..100,000 ft"),
            (
                "100000",
                5,
                "a velocity component within +-2,000 kt in column `vy`",
            ),
            (
                "40000",
                6,
                "a vertical rate within +-30,000 ft/min in column `vz`",
            ),
            ("1e11", 7, "a time within +-1e10 s in column `time`"),
        ] {
            let err = error(&with_field(1, column, bad));
            assert!(
                err.starts_with("s.daa:4:") && err.contains(expected),
                "{bad}: {err}"
            );
        }
        // Both components in range, together too fast.
        let err = error(&with_field(1, 4, "1500").replace(
            "Intruder, 34.5, -117.0, 17000, 1500, -600",
            "Intruder, 34.5, -117.0, 17000, 1500, -1500",
        ));
        assert!(
            err.contains("a ground speed within 0..2,000 kt from columns `vx` and `vy`"),
            "{err}"
        );
        // Polar velocities: a negative ground speed, a track of 400 deg.
        let polar = XYZ_POLAR.replace(
            "Traffic, 1, 0.5, 1100, 270, 120",
            "Traffic, 1, 0.5, 1100, 270, -5",
        );
        let err = error(&polar);
        assert!(
            err.contains("a ground speed within 0..2,000 kt in column `gs`, found `-5`"),
            "{err}"
        );
        let polar = XYZ_POLAR.replace("Traffic, 1, 0.5, 1100, 270", "Traffic, 1, 0.5, 1100, 400");
        assert!(error(&polar).contains("a track angle within -360..360 deg in column `trk`"));
        // Units are applied first: 33.8 rad of latitude is 1,937 deg.
        let rad = geodetic().replace("[deg], [deg]", "[rad], [deg]");
        let err = error(&rad);
        assert!(
            err.starts_with("s.daa:3:")
                && err.contains("a latitude within -90..90 deg in column `lat`, found `33.8`"),
            "{err}"
        );
    }

    const XYZ_POLAR: &str = "NAME sx sy sz trk gs vs time\n[none] [nmi] [nmi] [ft] [deg] [knot] [fpm] [s]\n\
Own, 0, 0, 1000, 90, 120, 0, 0\nTraffic, 1, 0.5, 1100, 270, 120, -60, 0\n\
Own, 0.0333333333, 0, 1000, 90, 120, 0, 1\nTraffic, 0.9666666667, 0.5, 1099, 270, 120, -60, 1\n";

    #[test]
    fn a_second_row_for_the_same_aircraft_and_time_is_refused() {
        // The intruder's row at t = 1 repeated (with another position) at the end: line 9.
        let text = geodetic() + "Intruder, 34.6, -117.0, 17000, 0, -600, 0, 1\n";
        let err = error(&text);
        assert!(
            err.starts_with("s.daa:9:")
                && err.contains("one row per aircraft and time")
                && err.contains("`Intruder` at t = 1 s (the first is line 6)"),
            "{err}"
        );
        // The same time written differently (1000 and 1e3 ms) is the same time.
        let ms = "NAME sx sy sz trk gs vs time\n[none] [nmi] [nmi] [ft] [deg] [knot] [fpm] [ms]\n\
Own, 0, 0, 1000, 90, 120, 0, 0\nTraffic, 1, 0.5, 1100, 270, 120, -60, 0\n\
Own, 0.0333333333, 0, 1000, 90, 120, 0, 1000\nTraffic, 0.9666666667, 0.5, 1099, 270, 120, -60, 1000\n";
        assert!(DaidalusScenario::parse(ms, Path::new("s.xyz")).is_ok());
        let dup = ms.to_string() + "Own, 0.0333333333, 0, 1000, 90, 120, 0, 1e3\n";
        assert!(error(&dup).contains("one row per aircraft and time"));
    }

    #[test]
    fn positions_that_jump_further_than_the_limits_are_refused() {
        // The intruder's t = 2 latitude one degree away (60 NM in a second).
        let err = error(&with_field(5, 1, "33.4"));
        assert!(
            err.starts_with("s.daa:8:")
                && err.contains("positions of `Intruder` consistent with at most 2,000 kt")
                && err.contains("since line 6"),
            "{err}"
        );
        // 10,000 ft of climb in a second.
        let err = error(&with_field(4, 3, "27000"));
        assert!(
            err.starts_with("s.daa:7:") && err.contains("ft/min"),
            "{err}"
        );
    }

    #[test]
    fn a_repeat_mark_on_the_first_row_is_refused() {
        let text = geodetic().replacen("Ownship,", "\",", 1);
        let err = error(&text);
        assert!(
            err.starts_with("s.daa:3:") && err.contains("first row"),
            "{err}"
        );
    }

    #[test]
    fn longitudes_across_the_antimeridian_stay_local() {
        let (x, y) = project(0.0, 179.99, 0.0, -179.99);
        assert!(x > 0.0 && x < 8_000.0 && y.abs() < 1e-9, "{x} {y}");
    }
}
