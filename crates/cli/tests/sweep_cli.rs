//! `casx sweep`: runs the real binary. Bad settings are refused before any work, naming the key
//! and what was expected; a sweep writes its files, shares tables between points that differ
//! only in online settings, refuses a directory holding another plan, and a killed sweep rerun
//! with the same arguments reuses the finished files and reaches the same bytes as an
//! uninterrupted one (at another thread count).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CASX: &str = env!("CARGO_BIN_EXE_casx");

fn casx(args: &[&str]) -> std::process::Output {
    Command::new(CASX)
        .current_dir(casx_testutil::repo_root())
        .args(args)
        .output()
        .expect("run casx")
}

#[test]
fn bad_settings_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("sweep");
    let out_arg = out.to_str().unwrap();
    for (args, expected) in [
        (
            vec!["--vary", "reward.alert_cots=1e-3"],
            "setting `reward.alert_cots` = 0.001",
        ),
        (
            vec!["--vary", "reward.alert_cots=1e-3"],
            "unknown field `alert_cots`",
        ),
        (
            vec!["--vary", "reward.alert_cost=abc"],
            "setting `reward.alert_cost` = abc: expected a number",
        ),
        (
            vec!["--vary", "reward.alert_cost=1e-3,-1"],
            "setting `reward.alert_cost` = -1",
        ),
        (
            vec!["--vary", "solve.tau_layers=2.5"],
            "setting `solve.tau_layers` = 2.5: expected an integer",
        ),
        (
            vec!["--vary", "online.hmd_gate_ft=-500"],
            "must be a finite number > 0 (ft), got -500",
        ),
        (
            vec!["--vary", "reward.alert_cost=1..2"],
            "a grid needs the number of values",
        ),
        (vec!["--vary", "reward.alert_cost"], "expected KEY=V1,V2"),
        (
            vec!["--vary", "reward.alert_cost=1e-3", "--sample", "lhs:0"],
            "expected grid or lhs:N",
        ),
        (
            vec!["--vary", "reward.alert_cost=1e-3", "--sets", "llcem:0"],
            "`llcem:0` is not llcem:N or opsuit:N",
        ),
        (
            vec!["--vary", "reward.alert_cost=1e-3", "--equipage", "ue"],
            "expected eu, ee or both",
        ),
        (
            vec!["--vary", "reward.alert_cost=1e-3", "--pilot-delay", "5"],
            "--pilot-delay: pilot delay `5`: expected `FIRST,SUBSEQUENT`",
        ),
        (
            vec!["--vary", "reward.alert_cost=1e-3", "--pilot-delay=-1,3"],
            "the first delay `-1` is not a number of seconds >= 0",
        ),
    ] {
        let mut full = vec!["sweep", "--logic", "horizontal-tiny", "--out", out_arg];
        full.extend(&args);
        let output = casx(&full);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
        assert!(!out.exists(), "{args:?} created {}", out.display());
    }
}

const FILES: [&str; 5] = [
    "sweep.json",
    "sweep.csv",
    "frontier.svg",
    "sweep.html",
    "operating_points.json",
];

fn sweep_args<'a>(out: &'a str, model_dir: &'a str, threads: &'a str) -> Vec<&'a str> {
    vec![
        "sweep",
        "--logic",
        "horizontal-tiny",
        "--vary",
        "reward.alert_cost=5e-4,2e-3",
        "--vary",
        "online.alert_threshold=0,0.02",
        "--sets",
        "llcem:150,opsuit:150",
        "--bootstrap-resamples",
        "100",
        "--seed",
        "3",
        "--model-dir",
        model_dir,
        "--threads",
        threads,
        "--out",
        out,
    ]
}

/// Flights written whole: a run file counts once its seal (`<file>.crc32`, written after it) is
/// in place; a kill between the two leaves a run that resume flies again.
fn runs_done(dir: &Path) -> usize {
    std::fs::read_dir(dir.join("runs"))
        .map(|entries| {
            entries
                .filter_map(Result::ok)
                .filter(|e| e.file_name().to_string_lossy().ends_with(".csv.crc32"))
                .count()
        })
        .unwrap_or(0)
}

#[test]
fn a_killed_sweep_resumes_to_the_same_bytes() {
    let Some(model_dir) = casx_testutil::encounter_model_dir() else {
        return;
    };
    let model_dir = model_dir.to_str().unwrap().to_string();
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole");
    let resumed = dir.path().join("resumed");

    // Uninterrupted, on 2 threads.
    let output = casx(&sweep_args(whole.to_str().unwrap(), &model_dir, "2"));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        stdout.contains("2 tables solved, 8 flights made"),
        "{stdout}"
    );

    // sweep.csv: one row per point, the table shared by points that differ only in the alert
    // threshold.
    let csv = std::fs::read_to_string(whole.join("sweep.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for column in [
        "point",
        "reward.alert_cost",
        "online.alert_threshold",
        "llcem_risk_ratio",
        "llcem_ci_low",
        "llcem_ci_high",
        "opsuit_alert_rate",
        "llcem_induced_risk",
        "opsuit_cross_track_dev_mean_ft",
        "non_dominated",
        "table_hash",
    ] {
        assert!(header.contains(&column), "{column}: {header:?}");
    }
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4, "{csv}");
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (hash, threshold) = (col("table_hash"), col("online.alert_threshold"));
    assert_eq!(rows[0][hash], rows[1][hash]);
    assert_ne!(rows[0][hash], rows[2][hash]);
    assert_eq!(rows[1][threshold], "0.02");
    assert_eq!(std::fs::read_dir(whole.join("tables")).unwrap().count(), 2);
    // A positive threshold delays first alerts: on the same encounters and seed it never alerts
    // more.
    let rate = col("opsuit_alert_rate");
    for pair in [(0, 1), (2, 3)] {
        let (a, b): (f64, f64) = (
            rows[pair.0][rate].parse().unwrap(),
            rows[pair.1][rate].parse().unwrap(),
        );
        assert!(b <= a, "threshold 0.02 alerts more ({b}) than 0 ({a})");
    }
    let svg = std::fs::read_to_string(whole.join("frontier.svg")).unwrap();
    assert!(svg.contains("paper H eu"), "the paper's point is labelled");
    let html = std::fs::read_to_string(whole.join("sweep.html")).unwrap();
    assert!(
        html.contains("the paper&#39;s H point is alert rate 0.0825"),
        "{html}"
    );
    // The page opens in a real browser and draws the frontier at its size.
    if let Some(browser) = casx_testutil::chromium::chromium() {
        casx_testutil::chromium::assert_figures_drawn(&browser, &html, dir.path(), 1);
    }

    // Killed after its first flight, on 1 thread.
    let mut child = Command::new(CASX)
        .current_dir(casx_testutil::repo_root())
        .args(sweep_args(resumed.to_str().unwrap(), &model_dir, "1"))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while runs_done(&resumed) == 0 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before its first flight was written"
        );
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no flight in 300 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let done = runs_done(&resumed);
    assert!(
        (1..8).contains(&done) && !resumed.join("sweep.csv").exists(),
        "the kill came too late to test resuming ({done} of 8 flights written)"
    );
    let output = casx(&sweep_args(resumed.to_str().unwrap(), &model_dir, "1"));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("reusing table horizontal-tiny"), "{stderr}");
    assert!(stderr.contains("reusing p00 llcem eu"), "{stderr}");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(stdout.contains("0 tables solved"), "{stdout}");
    for file in FILES {
        assert!(
            std::fs::read(whole.join(file)).unwrap() == std::fs::read(resumed.join(file)).unwrap(),
            "{file} differs between the uninterrupted and the resumed sweep"
        );
    }

    // The same directory with other options is refused.
    let mut other = sweep_args(resumed.to_str().unwrap(), &model_dir, "1");
    other[4] = "reward.alert_cost=1e-3";
    let output = casx(&other);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("holds a sweep with other options"),
        "{stderr}"
    );
}
