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
/// meridional and prime-vertical radii of curvature at the midpoint latitude.
fn project(lat0: f64, lon0: f64, lat: f64, lon: f64) -> (f64, f64) {
    let phi = (0.5 * (lat0 + lat)).to_radians();
    let w = 1.0 - WGS84_E2 * phi.sin().powi(2);
    let meridional = WGS84_A_FT * (1.0 - WGS84_E2) / w.powf(1.5);
    let prime_vertical = WGS84_A_FT / w.sqrt();
    (
        prime_vertical * phi.cos() * (lon - lon0).to_radians(),
        meridional * (lat - lat0).to_radians(),
    )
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
        let mut rows: BTreeMap<String, Vec<(f64, [f64; 6])>> = BTreeMap::new();
        let mut last_name = String::new();
        for (number, line) in lines {
            let fields = split_fields(line);
            if fields.len() != columns.len() {
                return Err(err(
                    number,
                    format!("{} fields, found {}", columns.len(), fields.len()),
                ));
            }
            let name = if fields[name_col] == "\"" {
                last_name.clone()
            } else {
                fields[name_col].to_string()
            };
            last_name = name.clone();
            let value = |k: usize| -> Result<f64> {
                fields[k]
                    .parse::<f64>()
                    .map(|v| v * factors[k])
                    .map_err(|_| {
                        err(
                            number,
                            format!("a number in column `{}`, found `{}`", columns[k], fields[k]),
                        )
                    })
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
            if !rows.contains_key(&name) {
                order.push(name.clone());
            }
            rows.entry(name).or_default().push((t, values));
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
        let origin = rows[&order[0]]
            .iter()
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|r| r.1)
            .expect("non-empty");
        let mut aircraft = Vec::new();
        for name in order {
            let mut states: Vec<DaaState> = rows[&name]
                .iter()
                .map(|&(t, v)| {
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
            states.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
            states.dedup_by(|a, b| a.t_s == b.t_s);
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
            let common: Vec<(DaaState, DaaState)> = own_states
                .iter()
                .filter_map(|o| states.iter().find(|s| s.t_s == o.t_s).map(|s| (*o, *s)))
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
