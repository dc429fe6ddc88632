//! `casx trace` through the real binary: the figure and page it writes, that the figure shows the
//! flight `casx simulate` flies (its advisories are those of `casx simulate --trace`, second for
//! second), and bad input refused by name before any work.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod common;
use common::{run_err, run_ok, tables_and_set};

/// The tiny H and V tables and a 12-encounter head-on set, made once.
fn fixture() -> &'static (tempfile::TempDir, PathBuf, PathBuf) {
    static FIXTURE: OnceLock<(tempfile::TempDir, PathBuf, PathBuf)> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        tables_and_set(
            &[
                ("horizontal-tiny", "horizontal-tiny.casxq"),
                ("vertical-tiny", "vertical-tiny.casxq"),
            ],
            &["--model", "headon", "--n", "12", "--seed", "5"],
        )
    })
}

/// `casx trace` of encounter `index` of the fixture's set, writing `out`; `extra` arguments.
fn trace_args<'a>(index: &'a str, own: &'a str, out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    let (_, tables, set) = fixture();
    let mut args = vec![
        "trace",
        "--encounters",
        set.to_str().unwrap(),
        "--index",
        index,
        "--own",
        own,
        "--tables",
        tables.to_str().unwrap(),
        "--seed",
        "11",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    args
}

/// The value of attribute `name` of the element that begins `element`.
fn attr<'a>(element: &'a str, name: &str) -> &'a str {
    let head = &element[..element.find('>').expect("element end")];
    let key = format!(" {name}=\"");
    let start = head
        .find(&key)
        .unwrap_or_else(|| panic!("no {name} in {head}"))
        + key.len();
    &head[start..start + head[start..].find('"').expect("quote")]
}

/// (aircraft, dimension) -> the advisory bands (name, from s, to s) the figure draws.
type Bands = BTreeMap<(String, String), Vec<(String, f64, f64)>>;

fn figure_bands(svg: &str) -> Bands {
    let mut bands = Bands::new();
    for (i, _) in svg.match_indices("data-aircraft=\"") {
        let element = &svg[svg[..i].rfind('<').unwrap()..];
        let key = (
            attr(element, "data-aircraft").to_string(),
            attr(element, "data-dimension").to_string(),
        );
        bands.entry(key).or_default().push((
            attr(element, "data-advisory").to_string(),
            attr(element, "data-from").parse().unwrap(),
            attr(element, "data-to").parse().unwrap(),
        ));
    }
    bands
}

/// The same bands read from `casx simulate --trace`'s rows of encounter `index`: runs of one
/// advisory other than COC, each second `[t, t + 1)`.
fn trace_csv_bands(trace_csv: &str, index: &str) -> Bands {
    let mut lines = trace_csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = lines
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|r| r[0] == index)
        .collect();
    assert!(rows.len() > 20, "encounter {index}: {} rows", rows.len());
    let mut bands = Bands::new();
    for (aircraft, prefix) in [("own", "own"), ("intruder", "int")] {
        for dimension in ["speed", "horizontal", "vertical"] {
            let c = col(&format!("{prefix}_{dimension}_adv"));
            let mut runs: Vec<(String, f64, f64)> = Vec::new();
            for row in &rows {
                let (name, t) = (row[c], row[col("t_s")].parse::<f64>().unwrap());
                if name.is_empty() || name == "COC" {
                    continue;
                }
                match runs.last_mut() {
                    Some(run) if run.0 == name && run.2 == t => run.2 = t + 1.0,
                    _ => runs.push((name.to_string(), t, t + 1.0)),
                }
            }
            if !runs.is_empty() {
                bands.insert((aircraft.into(), dimension.into()), runs);
            }
        }
    }
    bands
}

#[test]
fn writes_the_figure_and_its_page() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("enc3.svg");
    let stdout = run_ok(&trace_args("3", "V+H", &out, &[]));
    assert!(stdout.contains("encounter 3 (id 3)"), "{stdout}");
    let svg = std::fs::read_to_string(&out).unwrap();
    assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
    assert!(svg.ends_with("</svg>"));
    assert!(svg.contains("own V+H vs intruder unequipped"));
    assert!(svg.contains("headon.casxe"));
    for marker in ["cpa-own", "cpa-intruder", "cpa-time"] {
        assert!(
            svg.contains(&format!("data-marker=\"{marker}\"")),
            "{marker}"
        );
    }
    let html = std::fs::read_to_string(dir.path().join("enc3.html")).unwrap();
    assert!(html.starts_with("<!DOCTYPE html>"));
    assert!(html.contains(&svg), "the page embeds the figure");
    assert!(html.contains("<td>HMD at TCA (ft)</td>"));
    // Nothing else is left in the directory (no temporary files).
    let mut names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["enc3.html", "enc3.svg"]);

    // The page is drawn at its size in a real browser.
    if let Some(browser) = casx_testutil::chromium::chromium() {
        casx_testutil::chromium::assert_figures_drawn(&browser, &html, dir.path(), 1);
    }
}

#[test]
fn the_figure_shows_the_advisories_of_simulate_trace() {
    let (_, tables, set) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let mut compared = 0;
    for (own, intruder) in [("V+H", "unequipped"), ("V", "V")] {
        let csv = dir
            .path()
            .join(format!("{}-{intruder}.csv", own.replace('+', "")));
        run_ok(&[
            "simulate",
            "--encounters",
            set.to_str().unwrap(),
            "--own",
            own,
            "--intruder",
            intruder,
            "--tables",
            tables.to_str().unwrap(),
            "--seed",
            "11",
            "--out",
            csv.to_str().unwrap(),
            "--trace",
            "0,4,9",
        ]);
        let records = std::fs::read_to_string(&csv).unwrap();
        let header: Vec<&str> = records.lines().next().unwrap().split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let trace_csv = std::fs::read_to_string(csv.with_extension("trace.csv")).unwrap();
        for index in ["0", "4", "9"] {
            let svg_path = dir.path().join(format!("{own}-{intruder}-{index}.svg"));
            run_ok(&trace_args(
                index,
                own,
                &svg_path,
                &["--intruder", intruder],
            ));
            let svg = std::fs::read_to_string(&svg_path).unwrap();
            let expected = trace_csv_bands(&trace_csv, index);
            assert_eq!(
                figure_bands(&svg),
                expected,
                "{own} vs {intruder}, encounter {index}"
            );
            compared += usize::from(!expected.is_empty());
            if intruder != "unequipped" {
                assert!(svg.contains(">intruder vertical</text>"));
            }
            // The page's outcome is the CSV's record of the same flight.
            let record: Vec<&str> = records
                .lines()
                .skip(1)
                .map(|l| l.split(',').collect::<Vec<_>>())
                .find(|r| r[col("index")] == index)
                .unwrap();
            let html = std::fs::read_to_string(svg_path.with_extension("html")).unwrap();
            let hmd: f64 = record[col("hmd_ft")].parse().unwrap();
            assert!(
                html.contains(&format!("<td>HMD at TCA (ft)</td><td>{hmd:.1}</td>")),
                "{own} vs {intruder}, encounter {index}: HMD {hmd:.1}"
            );
            let nmac = if record[col("nmac")] == "true" {
                "yes"
            } else {
                "no"
            };
            assert!(html.contains(&format!("<td>NMAC</td><td>{nmac}</td>")));
        }
    }
    assert!(
        compared >= 3,
        "only {compared} traced flights had advisories: the comparison could not fail"
    );
}

#[test]
fn a_window_bounds_the_time_axis() {
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full.svg");
    run_ok(&trace_args("2", "V", &full, &["--window", "full"]));
    let svg = std::fs::read_to_string(&full).unwrap();
    assert!(svg.contains(">t = 0 .. "), "the full flight starts at 0 s");
    let part = dir.path().join("part.svg");
    run_ok(&trace_args("2", "V", &part, &["--window", "10,30"]));
    let svg = std::fs::read_to_string(&part).unwrap();
    assert!(svg.contains(">t = 10 .. 30 s</text>"));
}

#[test]
fn bad_input_is_refused_by_name_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.svg");
    let err = run_err(&trace_args("12", "V", &out, &[]));
    assert!(
        err.contains("--index 12") && err.contains("has 12 encounters"),
        "{err}"
    );
    let err = run_err(&trace_args("0", "Q", &out, &[]));
    assert!(err.contains("--own"), "{err}");
    let err = run_err(&trace_args("0", "V", &out, &["--intruder", "X+V"]));
    assert!(err.contains("--intruder"), "{err}");
    // The set has no speed table.
    let err = run_err(&trace_args("0", "S+V", &out, &[]));
    assert!(err.contains("speed"), "{err}");
    let err = run_err(&[
        "trace",
        "--encounters",
        fixture().2.to_str().unwrap(),
        "--index",
        "0",
        "--own",
        "V",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(err.contains("--tables"), "{err}");
    let err = run_err(&trace_args("0", "V", &dir.path().join("x.png"), &[]));
    assert!(err.contains(".svg"), "{err}");
    let err = run_err(&trace_args("0", "V", &out, &["--window", "30,10"]));
    assert!(err.contains("--window"), "{err}");
    let err = run_err(&trace_args(
        "0",
        "V",
        &dir.path().join("missing/x.svg"),
        &[],
    ));
    assert!(err.contains("does not exist"), "{err}");
    let err = run_err(&[
        "trace",
        "--encounters",
        dir.path().join("nope.casxe").to_str().unwrap(),
        "--index",
        "0",
        "--own",
        "none",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(err.contains("nope.casxe"), "{err}");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing written"
    );
}

#[test]
fn the_shared_flight_flags_keep_each_commands_help() {
    let simulate = run_ok(&["simulate", "--help"]);
    let trace = run_ok(&["trace", "--help"]);
    let stress = run_ok(&["stress", "--help"]);
    assert!(simulate.contains("DEGAS post mode"), "{simulate}");
    assert!(simulate.contains("(for example `S+H`)"), "{simulate}");
    let briefer = "Altimetry error: `analytic`, `sampled`, `none` (as for `casx simulate`)";
    for help in [&trace, &stress] {
        assert!(help.contains(briefer), "{help}");
        assert!(!help.contains("DEGAS post mode"), "{help}");
    }
    assert!(stress.contains("The ownship's logics: letters S, H, V joined by `+`"));
    assert!(trace.contains(
        "Change one online setting of a dimension's table: `DIM.KEY=VALUE` (as for `casx simulate`)"
    ));
    assert!(simulate.contains("Repeat for several"), "{simulate}");
    assert!(!stress.contains("--online") && !stress.contains("--no-coordination"));
}
