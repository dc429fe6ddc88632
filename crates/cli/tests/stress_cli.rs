//! `casx stress` through the real binary on a tiny generated set with the tiny vertical table:
//! the files it writes; every exported failure replays to its NMAC bit for bit through the real
//! `casx simulate` under another seed; the same failures at 1 and 2 threads; a rerun reuses the
//! finished encounters and redoes a damaged or foreign one; bad input refused by name before any
//! work.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod common;
use common::{run_err, run_ok, tables_and_set};

/// The tiny vertical table and 6 head-on encounters 15 s from TCA (the logic alerts late, so the
/// searches find failures within a small budget), made once.
fn fixture() -> &'static (tempfile::TempDir, PathBuf, PathBuf) {
    static FIXTURE: OnceLock<(tempfile::TempDir, PathBuf, PathBuf)> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        tables_and_set(
            &[("vertical-tiny", "vertical-tiny.casxq")],
            &[
                "--model",
                "headon",
                "--n",
                "6",
                "--seed",
                "5",
                "--param",
                "tca_s=15",
                "--param",
                "duration_s=30",
                "--param",
                "hmd_ft=0..400",
                "--param",
                "vmd_ft=0..150",
            ],
        )
    })
}

fn stress_args<'a>(out: &'a Path, extra: &[&'a str]) -> Vec<&'a str> {
    stress_on(fixture().2.to_str().unwrap(), "0..6", "40", out, extra)
}

fn stress_on<'a>(
    set: &'a str,
    index: &'a str,
    budget: &'a str,
    out: &'a Path,
    extra: &[&'a str],
) -> Vec<&'a str> {
    let tables = &fixture().1;
    let mut args = vec![
        "stress",
        "--encounters",
        set,
        "--index",
        index,
        "--own",
        "V",
        "--tables",
        tables.to_str().unwrap(),
        "--budget",
        budget,
        "--seed",
        "3",
        "--keep",
        "4",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    args
}

fn csv_rows(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut reader = csv::Reader::from_path(path).expect("csv");
    let header = reader
        .headers()
        .expect("header")
        .iter()
        .map(String::from)
        .collect();
    let rows = reader
        .records()
        .map(|r| r.expect("row").iter().map(String::from).collect())
        .collect();
    (header, rows)
}

fn column(header: &[String], name: &str) -> usize {
    header
        .iter()
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

#[test]
fn failures_replay_through_simulate_bit_for_bit() {
    let (_, tables, _) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("stress");
    run_ok(&stress_args(&out, &[]));
    for name in [
        "failures.csv",
        "summary.json",
        "failures.casxe",
        "most_likely_trace.csv",
        "most_likely.svg",
        "most_likely.html",
    ] {
        assert!(out.join(name).is_file(), "{name} missing");
    }
    let (header, rows) = csv_rows(&out.join("failures.csv"));
    let replay_col = column(&header, "replay_index");
    let exported: Vec<&Vec<String>> = rows.iter().filter(|r| !r[replay_col].is_empty()).collect();
    assert!(
        !exported.is_empty(),
        "no failure found: the test shows nothing"
    );

    // Replayed under another seed: each failure carries its own.
    let replay = dir.path().join("replay.csv");
    run_ok(&[
        "simulate",
        "--encounters",
        out.join("failures.casxe").to_str().unwrap(),
        "--own",
        "V",
        "--tables",
        tables.to_str().unwrap(),
        "--seed",
        "999",
        "--out",
        replay.to_str().unwrap(),
    ]);
    let (rh, replayed) = csv_rows(&replay);
    assert_eq!(replayed.len(), exported.len());
    let f64_of = |s: &str| s.parse::<f64>().expect("number").to_bits();
    for row in &exported {
        let at: usize = row[replay_col].parse().unwrap();
        let r = &replayed[at];
        assert_eq!(
            r[column(&rh, "nmac")],
            "true",
            "failure {row:?} did not replay"
        );
        assert_eq!(r[column(&rh, "id")], row[column(&header, "id")]);
        for name in ["hmd_ft", "vmd_ft"] {
            assert_eq!(
                f64_of(&r[column(&rh, name)]),
                f64_of(&row[column(&header, name)]),
                "{name} of {row:?}"
            );
        }
    }

    // The summary's metrics agree with the failures listed.
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let results = summary["results"].as_array().unwrap();
    assert_eq!(results.len(), 6 * 3);
    for r in results {
        let (enc, method) = (r["encounter"].to_string(), r["method"].as_str().unwrap());
        let listed: Vec<f64> = rows
            .iter()
            .filter(|x| x[0] == enc && x[column(&header, "method")] == method)
            .map(|x| x[column(&header, "log_likelihood")].parse().unwrap())
            .collect();
        assert_eq!(r["simulations"], 40);
        assert_eq!(r["failures"].as_u64().unwrap() as usize, listed.len());
        let best = listed.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        match r["best_log_likelihood"].as_f64() {
            // serde_json's default parser may miss the last bit; the CSV's value is exact.
            Some(b) => assert!((b - best).abs() <= 1e-12 * best.abs(), "{b} {best}"),
            None => assert!(listed.is_empty()),
        }
    }
    let html = std::fs::read_to_string(out.join("most_likely.html")).unwrap();
    assert!(html.contains("<svg"), "the page has no figure");
}

#[test]
fn same_failures_at_one_and_two_threads_and_resume_checks_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one");
    let two = dir.path().join("two");
    run_ok(&stress_args(&one, &["--threads", "1"]));
    run_ok(&stress_args(&two, &["--threads", "2"]));
    for name in ["failures.csv", "summary.json", "failures.casxe"] {
        assert_eq!(
            std::fs::read(one.join(name)).unwrap(),
            std::fs::read(two.join(name)).unwrap(),
            "{name} differs between 1 and 2 threads"
        );
    }
    // A rerun reuses every finished encounter and writes the same files.
    let before = std::fs::read(one.join("failures.csv")).unwrap();
    let stdout = run_ok(&stress_args(&one, &["--threads", "1"]));
    assert!(stdout.contains("reused 6 finished encounters"), "{stdout}");
    assert_eq!(std::fs::read(one.join("failures.csv")).unwrap(), before);
    // A damaged file and a foreign one (another budget's) are redone, not trusted.
    let damaged = one.join("encounters/2.json");
    let text = std::fs::read(&damaged).unwrap();
    std::fs::write(&damaged, &text[..text.len() / 2]).unwrap();
    let foreign = dir.path().join("foreign");
    let set = fixture().2.to_str().unwrap();
    run_ok(&stress_on(set, "4", "7", &foreign, &[]));
    std::fs::copy(
        foreign.join("encounters/4.json"),
        one.join("encounters/4.json"),
    )
    .unwrap();
    let stdout = run_ok(&stress_args(&one, &["--threads", "1"]));
    assert!(stdout.contains("reused 4 finished encounters"), "{stdout}");
    assert_eq!(std::fs::read(one.join("failures.csv")).unwrap(), before);
}

#[test]
fn bad_input_is_refused_by_name_before_any_work() {
    let (_, _, set) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("never");
    let set = set.to_str().unwrap();
    let cases: [(&str, &str, &[&str], &str); 4] = [
        ("0..6", "0", &[], "budget"),
        ("3..9", "40", &[], "--index 3..9: 8 is not in"),
        ("0..6", "40", &["--method", "mcts,beam"], "--method"),
        ("x", "40", &[], "--index `x`"),
    ];
    for (index, budget, extra, named) in cases {
        let err = run_err(&stress_on(set, index, budget, &out, extra));
        assert!(err.contains(named), "{index} {budget} {extra:?}: {err}");
        assert!(!out.exists(), "{extra:?}: work was done before the refusal");
    }
    // A failure set carries fixed disturbances: nothing left for the likelihoods to measure.
    let ok = dir.path().join("ok");
    run_ok(&stress_on(set, "0", "5", &ok, &[]));
    let failures = ok.join("failures.casxe");
    let err = run_err(&stress_on(failures.to_str().unwrap(), "0", "5", &out, &[]));
    assert!(err.contains("carry fixed disturbance"), "{err}");
    assert!(!out.exists());
}
