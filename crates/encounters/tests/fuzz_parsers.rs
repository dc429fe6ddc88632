//! Fuzz targets that stay (issue 23): the encounter-set file (`.casxe`) and DAIDALUS scenario
//! (`.daa` / `.xyz`) parsers on mutated valid inputs (bits flipped, bytes set, truncated,
//! deleted, inserted, spliced from elsewhere in the file; numbers swapped for hostile ones).
//! Each case must end in a correct parse or an error, never a panic.
//!
//! 2,000 cases per target in the normal test run; `scripts/fuzz.sh CASES` (PROPTEST_CASES)
//! runs more on demand.

use std::path::Path;

use casx_encounters::{
    DaidalusScenario, EncounterGenerator, GeometryGenerator, GeometryKind, SampleStats, SetHeader,
    SetReader, SetWriter, daa_limits,
};
use proptest::prelude::*;
use proptest::sample::Index;

use casx_testutil::fuzz::{apply, config, mutations};

// ---------------------------------------------------------------------------------------------
// Encounter-set files.

/// A valid set of crossing encounters (ranges, so records differ), made once: writing it syncs
/// the file, which would dominate the time of a case.
fn valid_set(_dir: &Path) -> Vec<u8> {
    static VALID: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    VALID
        .get_or_init(|| {
            let dir = tempfile::tempdir().unwrap();
            make_valid_set(dir.path())
        })
        .clone()
}

fn make_valid_set(dir: &Path) -> Vec<u8> {
    let crossing = GeometryGenerator::new(
        GeometryKind::Crossing,
        &[
            ("hmd_ft".into(), "-500..500".into()),
            ("own_vertical_rate_fpm".into(), "-1000..1000".into()),
            ("tca_s".into(), "20".into()),
        ],
    )
    .unwrap();
    let header = SetHeader::new(crossing.describe(), 3, 0, 4);
    let path = dir.join("valid.casxe");
    let mut w = SetWriter::create(&path, &header).unwrap();
    for i in 0..4 {
        w.write(&crossing.generate(3, i, &mut SampleStats::default()))
            .unwrap();
    }
    w.finish().unwrap();
    std::fs::read(&path).unwrap()
}

/// Reads a set file to the end: every encounter, or the first error. Returns the encounters
/// when the whole file was accepted.
fn read_all(path: &Path) -> Option<(SetHeader, Vec<casx_encounters::Encounter>)> {
    let reader = SetReader::open(path).ok()?;
    let header = reader.header().clone();
    let encounters: Result<Vec<_>, _> = reader.collect();
    encounters.ok().map(|e| (header, e))
}

/// An accepted file is what it says: as many encounters as announced, each with the header's
/// variables, and writing them again gives a file that reads back to the same bytes.
fn check_accepted(dir: &Path, header: &SetHeader, encounters: &[casx_encounters::Encounter]) {
    assert_eq!(encounters.len() as u64, header.count);
    let again = dir.join("again.casxe");
    let write = |encounters: &[casx_encounters::Encounter]| {
        let mut w = SetWriter::create(&again, header).unwrap();
        for e in encounters {
            assert_eq!(e.variables.len(), header.variable_names.len());
            w.write(e).unwrap();
        }
        w.finish().unwrap();
        std::fs::read(&again).unwrap()
    };
    let first = write(encounters);
    let (_, back) = read_all(&again).expect("a file this build wrote reads back");
    assert_eq!(write(&back), first);
}

/// The blocks of a valid set file: (start, length) of the header JSON and of each record's
/// payload (each block is followed by its CRC-32).
fn blocks(bytes: &[u8]) -> Vec<(usize, usize)> {
    let u32_at = |k: usize| u32::from_le_bytes(bytes[k..k + 4].try_into().unwrap()) as usize;
    let mut out = vec![(16, u32_at(12))];
    let mut at = 16 + u32_at(12) + 4;
    while at + 4 <= bytes.len() {
        let len = u32_at(at);
        out.push((at + 4, len));
        at += 4 + len + 4;
    }
    out
}

proptest! {
    #![proptest_config(config())]

    /// Raw damage: most is caught by the CRCs, lengths and magic; none may panic.
    #[test]
    fn damaged_set_files_are_read_or_refused(edits in mutations()) {
        let dir = tempfile::tempdir().unwrap();
        let mut bytes = valid_set(dir.path());
        for m in &edits {
            apply(&mut bytes, m);
        }
        let path = dir.path().join("damaged.casxe");
        std::fs::write(&path, &bytes).unwrap();
        if let Some((header, encounters)) = read_all(&path) {
            check_accepted(dir.path(), &header, &encounters);
        }
    }

    /// Damage behind a valid CRC (as a buggy writer would leave it): the header JSON or one
    /// record's payload mutated, its length and CRC-32 made right again, so the decoder itself
    /// meets the damage.
    #[test]
    fn damaged_blocks_with_valid_checksums_are_read_or_refused(
        block in any::<Index>(),
        edits in mutations(),
    ) {
        let dir = tempfile::tempdir().unwrap();
        let valid = valid_set(dir.path());
        let all = blocks(&valid);
        let (start, len) = all[block.index(all.len())];
        let mut payload = valid[start..start + len].to_vec();
        for m in &edits {
            apply(&mut payload, m);
        }
        let mut bytes = valid[..start - 4].to_vec();
        bytes.extend_from_slice(&(payload.len() as u32).to_le_bytes());
        bytes.extend_from_slice(&payload);
        bytes.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
        bytes.extend_from_slice(&valid[start + len + 4..]);
        let path = dir.path().join("damaged.casxe");
        std::fs::write(&path, &bytes).unwrap();
        if let Some((header, encounters)) = read_all(&path) {
            check_accepted(dir.path(), &header, &encounters);
        }
    }
}

#[test]
fn the_valid_set_reads_back() {
    let dir = tempfile::tempdir().unwrap();
    let bytes = valid_set(dir.path());
    let path = dir.path().join("v.casxe");
    std::fs::write(&path, &bytes).unwrap();
    let (header, encounters) = read_all(&path).unwrap();
    assert_eq!(encounters.len(), 4);
    check_accepted(dir.path(), &header, &encounters);
    assert_eq!(blocks(&bytes).len(), 5);
}

// ---------------------------------------------------------------------------------------------
// DAIDALUS scenarios.

const GEODETIC: &str = "NAME, lat, lon, alt, vx, vy, vz, time\n\
unitless, [deg], [deg], [ft], [knot], [knot], [fpm], [s]\n\
Ownship, 33.8149396, -117.0, 17000.0, 0.0, 200.0, 0.0, 0.0\n\
Intruder, 34.55753661, -117.00284125, 17000.0, 0.0, -600.0, 0.0, 0.0\n\
Ownship, 33.81586718, -117.0, 17000.0, 0.0, 200.0, 0.0, 1.0\n\
Intruder, 34.55475412, -117.00284125, 17000.0, 0.0, -600.0, 0.0, 1.0\n\
Ownship, 33.81679476, -117.0, 17000.0, 0.0, 200.0, 0.0, 2.0\n\
Intruder, 34.55197163, -117.00284125, 17000.0, 0.0, -600.0, 0.0, 2.0\n";

const EUCLIDEAN: &str = "# comment\nfiletype = history\nNAME sx sy sz trk gs vs time\n\
[none] [nmi] [nmi] [ft] [deg] [knot] [fpm] [s]\n\
Own, 0, 0, 1000, 90, 120, 0, 0\nTraffic, 1, 0.5, 1100, 270, 120, -60, 0\n\
\" , 0.9666666667, 0.5, 1099, 270, 120, -60, 1\nOwn, 0.0333333333, 0, 1000, 90, 120, 0, 1\n\
Traffic2, -1, -0.5, 900, 45, 90, 500, 1\nTraffic2, -0.98, -0.48, 908, 45, 90, 500, 2\n\
Own, 0.0666666667, 0, 1000, 90, 120, 0, 2\n";

/// The fixtures, and the shared scenarios when `../shared` is there.
fn scenarios() -> Vec<String> {
    let mut out = vec![GEODETIC.to_string(), EUCLIDEAN.to_string()];
    if let Some(dir) = casx_testutil::shared_path("data/daidalus-scenarios") {
        for file in ["H1.daa", "C1_0_120_W.daa", "H0_0_120.xyz"] {
            if let Ok(text) = std::fs::read_to_string(dir.join(file)) {
                // The first 40 lines keep a case fast (and still hold both aircraft).
                out.push(text.lines().take(40).collect::<Vec<_>>().join("\n"));
            }
        }
    }
    out
}

/// Values a hostile file might carry in place of a number.
const HOSTILE_NUMBERS: [&str; 16] = [
    "NaN",
    "inf",
    "-inf",
    "1e400",
    "-1e400",
    "95",
    "-91",
    "181",
    "1e308",
    "-0",
    "0",
    "1e-320",
    "100000",
    "-100000",
    "9223372036854775807",
    "\"",
];

/// Replaces the `which`-th number-like field of the text with `value`.
fn replace_number(text: &str, which: Index, value: &str) -> String {
    let spans: Vec<(usize, usize)> = text
        .match_indices(|c: char| c.is_ascii_digit())
        .map(|(k, _)| k)
        .fold(Vec::new(), |mut spans: Vec<(usize, usize)>, k| {
            match spans.last_mut() {
                Some((_, end)) if *end == k => *end = k + 1,
                _ => spans.push((k, k + 1)),
            }
            spans
        });
    if spans.is_empty() {
        return text.to_string();
    }
    let (start, end) = spans[which.index(spans.len())];
    // Take the whole number: sign, digits, point, exponent.
    let bytes = text.as_bytes();
    let mut s = start;
    while s > 0 && matches!(bytes[s - 1], b'-' | b'+' | b'.' | b'0'..=b'9') {
        s -= 1;
    }
    let mut e = end;
    while e < bytes.len() && matches!(bytes[e], b'.' | b'e' | b'E' | b'-' | b'+' | b'0'..=b'9') {
        e += 1;
    }
    format!("{}{value}{}", &text[..s], &text[e..])
}

/// An accepted scenario holds only what the limits allow, and its encounters are finite.
fn check_scenario(text: &str) {
    let Ok(scenario) = DaidalusScenario::parse(text, Path::new("f.daa")) else {
        return;
    };
    assert!(scenario.aircraft.len() >= 2);
    for (name, states) in &scenario.aircraft {
        assert!(!states.is_empty(), "{name}");
        for w in states.windows(2) {
            assert!(w[0].t_s < w[1].t_s, "{name}: one state per time, in order");
        }
        for s in states {
            let st = &s.state;
            assert!(s.t_s.abs() <= daa_limits::MAX_TIME_S);
            assert!(
                (daa_limits::MIN_ALTITUDE_FT..=daa_limits::MAX_ALTITUDE_FT).contains(&st.h_ft),
                "{name}: {st:?}"
            );
            assert!(st.ground_speed_fps <= daa_limits::MAX_SPEED_FPS * (1.0 + 1e-12));
            assert!(st.vertical_rate_fps.abs() <= daa_limits::MAX_VERTICAL_RATE_FPS);
            assert!(st.x_ft.is_finite() && st.y_ft.is_finite() && st.heading_rad.is_finite());
        }
    }
    if let Ok(encounters) = scenario.encounters() {
        for e in encounters {
            for track in [&e.own, &e.intruder] {
                for s in track.states() {
                    assert!(s.x_ft.is_finite() && s.y_ft.is_finite() && s.h_ft.is_finite());
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn damaged_scenarios_are_read_or_refused(which in any::<Index>(), edits in mutations()) {
        let all = scenarios();
        let mut bytes = all[which.index(all.len())].clone().into_bytes();
        for m in &edits {
            apply(&mut bytes, m);
        }
        check_scenario(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn hostile_numbers_in_scenarios_are_read_or_refused(
        which in any::<Index>(),
        fields in prop::collection::vec((any::<Index>(), any::<Index>()), 1..4),
    ) {
        let all = scenarios();
        let mut text = all[which.index(all.len())].clone();
        for (field, value) in &fields {
            text = replace_number(&text, *field, HOSTILE_NUMBERS[value.index(HOSTILE_NUMBERS.len())]);
        }
        check_scenario(&text);
    }
}

#[test]
fn the_fixtures_parse() {
    for text in scenarios() {
        let s = DaidalusScenario::parse(&text, Path::new("f.daa")).unwrap();
        assert!(!s.encounters().unwrap().is_empty());
    }
    let nan = GEODETIC.replace("17000.0, 0.0, -600.0", "NaN, 0.0, -600.0");
    assert!(DaidalusScenario::parse(&nan, Path::new("f")).is_err());
}
