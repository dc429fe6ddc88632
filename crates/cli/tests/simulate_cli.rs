//! `casx simulate` and `casx merge` through the real binary: outputs, sharding and merging
//! (byte-identical), thread-count independence, and clear errors before any work starts.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

mod common;
use common::{casx, run_err, run_ok, tables_and_set};

/// A directory with the tiny H and V tables and a 30-encounter head-on set, made once.
fn fixture() -> &'static (tempfile::TempDir, PathBuf, PathBuf) {
    static FIXTURE: OnceLock<(tempfile::TempDir, PathBuf, PathBuf)> = OnceLock::new();
    FIXTURE.get_or_init(|| {
        // File names are deliberately unrelated to the dimensions.
        let fixture = tables_and_set(
            &[("horizontal-tiny", "a.casxq"), ("vertical-tiny", "b.casxq")],
            &["--model", "headon", "--n", "30", "--seed", "3"],
        );
        std::fs::write(fixture.1.join("notes.txt"), "not a table").unwrap();
        fixture
    })
}

fn simulate(out: &Path, own: &str, extra: &[&str]) {
    let (_, tables, set) = fixture();
    let mut args = vec![
        "simulate",
        "--encounters",
        set.to_str().unwrap(),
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
    run_ok(&args);
}

/// `casx simulate` of the fixture's set with the H table and `extra` arguments, which must fail:
/// its standard error.
fn simulate_h_err(out: &Path, extra: &[&str]) -> String {
    let (_, tables, set) = fixture();
    let mut args = vec![
        "simulate",
        "--encounters",
        set.to_str().unwrap(),
        "--own",
        "H",
        "--tables",
        tables.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run_err(&args)
}

#[test]
fn writes_csv_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("vh.csv");
    simulate(&out, "V+H", &["--threads", "2"]);
    let text = std::fs::read_to_string(&out).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    for column in [
        "id",
        "weight",
        "p_nmac",
        "nmac",
        "alerted",
        "first_alert_s",
        "min_hsep_ft",
        "min_vsep_ft",
        "rel_heading_deg",
    ] {
        assert!(header.contains(&column), "missing column {column}");
    }
    assert_eq!(text.lines().count(), 31);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("vh.summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["encounters"], 30);
    assert!(summary["alert_rate"].as_f64().unwrap() > 0.5, "{summary}");
    assert!(
        summary["p_nmac_weighted"].as_f64().unwrap()
            < summary["p_nmac_nominal_weighted"].as_f64().unwrap()
    );
    // No temporary file is left behind.
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

#[test]
fn shards_merge_into_the_unsharded_file_and_threads_do_not_matter() {
    let dir = tempfile::tempdir().unwrap();
    let whole = dir.path().join("whole.csv");
    simulate(&whole, "H", &["--threads", "1"]);
    let two = dir.path().join("two.csv");
    simulate(&two, "H", &["--threads", "2"]);
    assert!(
        std::fs::read(&whole).unwrap() == std::fs::read(&two).unwrap(),
        "1 and 2 threads differ"
    );
    let mut shards = Vec::new();
    for i in [2, 0, 1] {
        let path = dir.path().join(format!("shard{i}.csv"));
        simulate(&path, "H", &["--shard", &format!("{i}/3")]);
        shards.push(path);
    }
    let merged = dir.path().join("merged.csv");
    let mut args = vec!["merge", "--out", merged.to_str().unwrap()];
    args.extend(shards.iter().map(|p| p.to_str().unwrap()));
    run_ok(&args);
    assert!(
        std::fs::read(&whole).unwrap() == std::fs::read(&merged).unwrap(),
        "merged shards differ from the unsharded run"
    );
    let a: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("whole.summary.json")).unwrap(),
    )
    .unwrap();
    let b: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("merged.summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(a["p_nmac_weighted"], b["p_nmac_weighted"]);
    assert_eq!(a["alert_rate"], b["alert_rate"]);
    // A missing shard is an error, and nothing is written.
    let partial = dir.path().join("partial.csv");
    let err = run_err(&[
        "merge",
        "--out",
        partial.to_str().unwrap(),
        shards[0].to_str().unwrap(),
        shards[1].to_str().unwrap(),
    ]);
    assert!(err.contains("missing"), "{err}");
    assert!(!partial.exists());
}

#[test]
fn bad_inputs_fail_before_any_work() {
    let (_, tables, set) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.csv");
    let o = out.to_str().unwrap();
    let t = tables.to_str().unwrap();
    let s = set.to_str().unwrap();
    // No speed table in the directory.
    let err = run_err(&[
        "simulate",
        "--encounters",
        s,
        "--own",
        "S+H",
        "--tables",
        t,
        "--out",
        o,
    ]);
    assert!(err.contains("no speed table"), "{err}");
    // Two horizontal tables.
    let dup = dir.path().join("dup");
    std::fs::create_dir(&dup).unwrap();
    for f in ["a.casxq", "b.casxq"] {
        std::fs::copy(tables.join(f), dup.join(f)).unwrap();
    }
    std::fs::copy(tables.join("a.casxq"), dup.join("zz.casxq")).unwrap();
    let err = run_err(&[
        "simulate",
        "--encounters",
        s,
        "--own",
        "H",
        "--tables",
        dup.to_str().unwrap(),
        "--out",
        o,
    ]);
    assert!(err.contains("two horizontal tables"), "{err}");
    // A file that claims to be a table but is not a logic table.
    let bad = dir.path().join("bad");
    std::fs::create_dir(&bad).unwrap();
    std::fs::write(bad.join("x.casxq"), b"CASXQTAB garbage").unwrap();
    let err = run_err(&[
        "simulate",
        "--encounters",
        s,
        "--own",
        "H",
        "--tables",
        bad.to_str().unwrap(),
        "--out",
        o,
    ]);
    assert!(err.contains("x.casxq"), "{err}");
    // An encounter file of another format version.
    let mut bytes = std::fs::read(set).unwrap();
    bytes[8..12].copy_from_slice(&99u32.to_le_bytes());
    let other = dir.path().join("v99.casxe");
    std::fs::write(&other, bytes).unwrap();
    let err = run_err(&[
        "simulate",
        "--encounters",
        other.to_str().unwrap(),
        "--own",
        "H",
        "--tables",
        t,
        "--out",
        o,
    ]);
    assert!(err.contains("99") || err.contains("version"), "{err}");
    // Bad logic set and shard texts.
    let err = run_err(&[
        "simulate",
        "--encounters",
        s,
        "--own",
        "H+X",
        "--tables",
        t,
        "--out",
        o,
    ]);
    assert!(err.contains("unknown dimension"), "{err}");
    let err = run_err(&[
        "simulate",
        "--encounters",
        s,
        "--own",
        "H",
        "--tables",
        t,
        "--out",
        o,
        "--shard",
        "3/3",
    ]);
    assert!(err.contains("shard"), "{err}");
    assert!(!out.exists());
    assert_eq!(
        std::fs::read_dir(dir.path())
            .unwrap()
            .filter(|e| e.as_ref().unwrap().path().is_file())
            .count(),
        1
    );
}

#[test]
fn baseline_needs_no_tables() {
    let (_, _, set) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("none.csv");
    let stdout = run_ok(&[
        "simulate",
        "--encounters",
        set.to_str().unwrap(),
        "--own",
        "none",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(stdout.contains("alert rate"), "{stdout}");
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("none.summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(summary["alert_rate"], 0.0);
    assert_eq!(
        summary["p_nmac_weighted"],
        summary["p_nmac_nominal_weighted"]
    );
}

#[test]
fn a_set_that_begins_inside_the_alerting_region_is_reported() {
    let (_, tables, _) = fixture();
    let dir = tempfile::tempdir().unwrap();
    // Head-on, CPA 6 s after the start: every alert comes in the first 5 s of surveillance.
    let set = dir.path().join("late.casxe");
    run_ok(&[
        "encounters",
        "generate",
        "--model",
        "headon",
        "--n",
        "10",
        "--seed",
        "3",
        "--out",
        set.to_str().unwrap(),
        "--param",
        "tca_s=6",
    ]);
    let out = dir.path().join("late.csv");
    let stdout = run_ok(&[
        "simulate",
        "--encounters",
        set.to_str().unwrap(),
        "--own",
        "H",
        "--tables",
        tables.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        stdout.contains("alerts at start  1.0000 of 10 alerted encounters (weighted 1.0000)")
            && stdout.contains("over 1%"),
        "{stdout}"
    );
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("late.summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(summary["alerts_at_start"]["at_start"], 10);
    assert_eq!(summary["run"]["track_initiation_reports"], 3);
    // No record alerts before the track is established (3 reports: t = 2 s).
    let records = casx_sim::read_records(&out).unwrap();
    assert!(
        records
            .iter()
            .all(|r| r.first_alert_s.is_some_and(|t| t >= 2.0))
    );
    // With one report the logic is queried at t = 0, and alerts there.
    let first = dir.path().join("first.csv");
    run_ok(&[
        "simulate",
        "--encounters",
        set.to_str().unwrap(),
        "--own",
        "H",
        "--tables",
        tables.to_str().unwrap(),
        "--out",
        first.to_str().unwrap(),
        "--track-initiation",
        "1",
    ]);
    let records = casx_sim::read_records(&first).unwrap();
    assert!(records.iter().any(|r| r.first_alert_s == Some(0.0)));
    let err = run_err(&[
        "simulate",
        "--encounters",
        set.to_str().unwrap(),
        "--own",
        "H",
        "--tables",
        tables.to_str().unwrap(),
        "--out",
        first.to_str().unwrap(),
        "--track-initiation",
        "0",
    ]);
    assert!(err.contains("track_initiation_reports"), "{err}");
}

#[test]
fn progress_goes_to_a_log_as_plain_lines() {
    // stderr is a pipe here, as in a batch job's log: no bar, but plain progress lines.
    let (_, tables, set) = fixture();
    let dir = tempfile::tempdir().unwrap();
    let out = casx()
        .args([
            "simulate",
            "--encounters",
            set.to_str().unwrap(),
            "--own",
            "H",
            "--tables",
        ])
        .arg(tables)
        .arg("--out")
        .arg(dir.path().join("p.csv"))
        .output()
        .unwrap();
    assert!(out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("progress: simulate 0/30 (0%)"), "{err}");
    assert!(
        !err.contains('\r') && !err.contains("\u{1b}["),
        "terminal control codes: {err:?}"
    );
}

#[test]
fn a_trace_replays_each_traced_flight_second_by_second() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("h.csv");
    simulate(&out, "H", &["--trace", "0,7,29"]);
    let records = std::fs::read_to_string(&out).unwrap();
    let header: Vec<&str> = records.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let trace = std::fs::read_to_string(dir.path().join("h.trace.csv")).unwrap();
    let theader: Vec<&str> = trace.lines().next().unwrap().split(',').collect();
    let tcol = |name: &str| theader.iter().position(|h| *h == name).unwrap();
    let rows: Vec<Vec<&str>> = trace
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    let mut traced = 0;
    for index in ["0", "7", "29"] {
        let record: Vec<&str> = records
            .lines()
            .skip(1)
            .map(|l| l.split(',').collect::<Vec<_>>())
            .find(|r| r[col("index")] == index)
            .unwrap();
        let steps: Vec<&Vec<&str>> = rows.iter().filter(|r| r[0] == index).collect();
        assert!(steps.len() > 20, "encounter {index}: {} steps", steps.len());
        for (k, step) in steps.iter().enumerate() {
            assert_eq!(step[tcol("t_s")], k.to_string(), "one row a second from 0");
            // Only the horizontal dimension is equipped; the intruder is not.
            assert!(!step[tcol("own_horizontal_adv")].is_empty());
            assert!(step[tcol("own_vertical_adv")].is_empty());
            assert!(step[tcol("int_horizontal_adv")].is_empty());
        }
        // The first second with an advisory in force is the record's first alert.
        let first_alert = steps
            .iter()
            .find(|s| s[tcol("own_horizontal_adv")] != "COC")
            .map(|s| s[tcol("t_s")].parse::<f64>().unwrap());
        let recorded = record[col("first_alert_s")];
        match first_alert {
            Some(t) => assert_eq!(recorded.parse::<f64>().unwrap(), t, "encounter {index}"),
            None => assert!(recorded.is_empty(), "encounter {index}"),
        }
        traced += usize::from(first_alert.is_some());
        // The record's minimum separation is monitored between the seconds too: never above the
        // trace's, and within one second of flight of it.
        let trace_min = steps
            .iter()
            .map(|s| s[tcol("hsep_ft")].parse::<f64>().unwrap())
            .fold(f64::INFINITY, f64::min);
        let min_hsep: f64 = record[col("min_hsep_ft")].parse().unwrap();
        assert!(min_hsep <= trace_min + 1e-6, "{min_hsep} > {trace_min}");
        assert!(trace_min - min_hsep < 1000.0, "{min_hsep} vs {trace_min}");
    }
    assert!(
        traced > 0,
        "no traced encounter alerted: the check above could not fail"
    );
    // The CSV is the run without a trace, byte for byte.
    let plain = dir.path().join("plain.csv");
    simulate(&plain, "H", &[]);
    assert_eq!(records, std::fs::read_to_string(&plain).unwrap());
}

#[test]
fn the_pilot_delay_is_an_input_and_is_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let classic = dir.path().join("classic.csv");
    let prompt = dir.path().join("prompt.csv");
    simulate(&classic, "H", &[]);
    simulate(&prompt, "H", &["--pilot-delay", "0,0"]);
    let summary = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(name)).unwrap()).unwrap()
    };
    assert_eq!(summary("classic.summary.json")["run"]["pilot_delay"], "5,3");
    assert_eq!(summary("prompt.summary.json")["run"]["pilot_delay"], "0,0");
    // A prompt pilot flies a different path: the records differ.
    assert_ne!(
        std::fs::read_to_string(&classic).unwrap(),
        std::fs::read_to_string(&prompt).unwrap()
    );
    let o = dir.path().join("x.csv");
    for (bad, expected) in [
        ("5", "FIRST,SUBSEQUENT"),
        ("-1,3", "first delay `-1`"),
        ("5,soon", "subsequent delay `soon`"),
    ] {
        let err = simulate_h_err(&o, &[&format!("--pilot-delay={bad}")]);
        assert!(
            err.contains("--pilot-delay") && err.contains(expected),
            "{bad}: {err}"
        );
    }
    let err = simulate_h_err(&o, &["--trace", "30"]);
    assert!(
        err.contains("--trace") && err.contains("30 encounters"),
        "{err}"
    );
    assert!(!o.exists(), "nothing is written for a bad input");
}

#[test]
fn online_settings_can_be_changed_for_a_run() {
    let dir = tempfile::tempdir().unwrap();
    let quiet = dir.path().join("quiet.csv");
    simulate(
        &quiet,
        "H",
        &["--online", "horizontal.alert_threshold=1000"],
    );
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("quiet.summary.json")).unwrap(),
    )
    .unwrap();
    // No first alert can beat COC by 1000: nothing alerts (the head-on set alerts without it).
    assert_eq!(summary["alert_rate"].as_f64().unwrap(), 0.0, "{summary}");
    assert_eq!(
        summary["run"]["online_overrides"][0],
        "horizontal.alert_threshold=1000"
    );
    let plain = dir.path().join("plain.csv");
    simulate(&plain, "H", &[]);
    let plain: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("plain.summary.json")).unwrap(),
    )
    .unwrap();
    assert!(plain["alert_rate"].as_f64().unwrap() > 0.5, "{plain}");
    let o = dir.path().join("x.csv");
    for (bad, expected) in [
        ("horizontal.no_such_setting=1", "no_such_setting"),
        ("vertical.alert_threshold=0", "no vertical logic"),
        (
            "horizontal.first_alert_lead_s=-1",
            "online.first_alert_lead_s",
        ),
        ("horizontal.coaltitude_ft=50", "online.coaltitude_ft"),
        ("lateral.alert_threshold=0", "not a dimension"),
        ("horizontal-alert_threshold", "DIM.KEY=VALUE"),
    ] {
        let err = simulate_h_err(&o, &["--online", bad]);
        assert!(err.contains(expected), "{bad}: {err}");
    }
    assert!(!o.exists());
}

#[test]
fn summary_gives_the_advisory_behaviour_of_each_dimension_flown() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("vh.csv");
    let (_, tables, set) = fixture();
    let stdout = run_ok(&[
        "simulate",
        "--encounters",
        set.to_str().unwrap(),
        "--own",
        "V+H",
        "--tables",
        tables.to_str().unwrap(),
        "--seed",
        "11",
        "--out",
        out.to_str().unwrap(),
    ]);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("vh.summary.json")).unwrap())
            .unwrap();
    let dims = summary["advisory_behaviour"].as_array().expect("an array");
    // Dimension order S, H, V; speed is not flown.
    let names: Vec<&str> = dims
        .iter()
        .map(|d| d["dimension"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["horizontal", "vertical"]);
    // Recompute the per-encounter figures from the CSV's per-dimension columns.
    let records = casx_sim::read_records(&out).unwrap();
    let mut checked = 0;
    for (d, json) in [
        casx_sim::Dimension::Horizontal,
        casx_sim::Dimension::Vertical,
    ]
    .into_iter()
    .zip(dims)
    {
        let alerted: Vec<casx_sim::DimensionBehaviour> = records
            .iter()
            .map(|r| r.behaviour(d))
            .filter(|b| b.alerted())
            .collect();
        let b = &json["per_encounter"];
        if alerted.is_empty() {
            assert!(b.is_null(), "{json}");
            continue;
        }
        checked += 1;
        let n = alerted.len() as f64;
        let share = |f: fn(&casx_sim::DimensionBehaviour) -> bool| {
            alerted.iter().filter(|b| f(b)).count() as f64 / n
        };
        let mut changes: Vec<u32> = alerted.iter().map(|b| b.changes).collect();
        changes.sort_unstable();
        assert_eq!(b["alerted"], alerted.len());
        assert_eq!(
            b["changes_median"].as_f64().unwrap(),
            f64::from(changes[(changes.len() - 1) / 2]),
            "lower median"
        );
        let mean = changes.iter().map(|&c| f64::from(c)).sum::<f64>() / n;
        assert!((b["changes_mean"].as_f64().unwrap() - mean).abs() < 1e-12);
        for (field, value) in [
            ("strengthened", share(|b| b.strengthenings > 0)),
            ("reversed", share(|b| b.reversals > 0)),
            ("realerted", share(|b| b.realerts > 0)),
            (
                "changed_early",
                share(|b| {
                    b.first_change_s
                        .is_some_and(|t| t - b.first_alert_s.unwrap() <= 5.0)
                }),
            ),
        ] {
            assert!(
                (b[field].as_f64().unwrap() - value).abs() < 1e-12,
                "{field}: {b} vs {value}"
            );
        }
        let alert_s = alerted.iter().map(|b| b.alert_s).sum::<f64>() / n;
        assert!((b["alert_s_mean"].as_f64().unwrap() - alert_s).abs() < 1e-9);
        assert!(b["alert_s_mean"].as_f64().unwrap() > 0.0);
        assert!(b["alert_span_s_mean"].as_f64().unwrap() >= b["alert_s_mean"].as_f64().unwrap());
        assert_eq!(json["by_weight"]["weighting"], "by_weight");
        assert!(
            stdout.contains(&format!(
                "{} advisories {} alerted encounters: changes median",
                d.name(),
                alerted.len()
            )),
            "{stdout}"
        );
    }
    assert!(checked >= 1, "no dimension alerted: {summary}");
    // A merge of shards gives the same figures.
    let mut shards = Vec::new();
    for i in 0..2 {
        let path = dir.path().join(format!("part{i}.csv"));
        simulate(&path, "V+H", &["--shard", &format!("{i}/2")]);
        shards.push(path);
    }
    let merged = dir.path().join("merged.csv");
    let mut args = vec!["merge", "--out", merged.to_str().unwrap()];
    args.extend(shards.iter().map(|p| p.to_str().unwrap()));
    run_ok(&args);
    let merged: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("merged.summary.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(merged["advisory_behaviour"], summary["advisory_behaviour"]);
}
