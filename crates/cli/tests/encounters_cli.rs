//! `casx encounters generate | info | export` run as the real binary in a temporary directory.

use std::path::Path;
use std::process::{Command, Output};

fn casx(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_casx"))
        .args(args)
        .current_dir(dir)
        .env("CASX_OFFLINE", "1")
        .env("XDG_CACHE_HOME", dir.join("cache"))
        .env_remove("CASX_MODEL_DIR")
        .output()
        .expect("the casx binary runs")
}

fn model_dir() -> Option<String> {
    casx_testutil::encounter_model_dir().map(|d| d.display().to_string())
}

#[test]
fn generate_info_export_llcem() {
    let Some(models) = model_dir() else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = casx(
        dir.path(),
        &[
            "encounters",
            "generate",
            "--model",
            "llcem",
            "--n",
            "300",
            "--seed",
            "5",
            "--out",
            "set.casxe",
            "--threads",
            "2",
            "--model-dir",
            &models,
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("wrote 300 llcem encounters"));
    // Only the set remains in the directory (the temporary file was renamed).
    let names: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, vec![std::ffi::OsString::from("set.casxe")]);

    // The same set at 1 thread is byte-identical.
    let out = casx(
        dir.path(),
        &[
            "encounters",
            "generate",
            "--model",
            "llcem",
            "--n",
            "300",
            "--seed",
            "5",
            "--out",
            "one.casxe",
            "--threads",
            "1",
            "--model-dir",
            &models,
        ],
    );
    assert!(out.status.success());
    assert_eq!(
        std::fs::read(dir.path().join("set.casxe")).unwrap(),
        std::fs::read(dir.path().join("one.casxe")).unwrap()
    );

    let out = casx(dir.path(), &["encounters", "info", "set.casxe", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["summary"]["count"], 300);
    assert_eq!(json["summary"]["weight_sum"], 300.0);
    assert_eq!(json["header"]["model"], "llcem");
    assert_eq!(json["header"]["seed"], 5);
    let hmd_total: u64 = json["summary"]["hmd_ft"]["counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_u64().unwrap())
        .sum();
    assert_eq!(hmd_total, 300);

    let out = casx(dir.path(), &["encounters", "info", "set.casxe"]);
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("encounters: 300"));

    let out = casx(
        dir.path(),
        &[
            "encounters",
            "export",
            "set.casxe",
            "--csv",
            "set.csv",
            "--tracks",
            "tracks.csv",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.path().join("set.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("id,weight,hmd_ft,vmd_ft,rel_heading_deg,tca_s,A,L,chi,beta_deg"),
        "{header}"
    );
    assert_eq!(lines.count(), 300);
    let tracks = std::fs::read_to_string(dir.path().join("tracks.csv")).unwrap();
    assert!(tracks.starts_with("id,aircraft,t_s,x_ft,y_ft,h_ft"));
    // 300 encounters x 2 aircraft x 261 states (the default lead: 210 s before the model's
    // 50 s window) + header.
    assert_eq!(tracks.lines().count(), 300 * 2 * 261 + 1);
}

#[test]
fn geometry_set_known_answer_and_errors() {
    let dir = tempfile::tempdir().unwrap();
    let out = casx(
        dir.path(),
        &[
            "encounters",
            "generate",
            "--model",
            "headon",
            "--n",
            "4",
            "--out",
            "h.casxe",
            "--param",
            "vmd_ft=0",
            "--param",
            "hmd_ft=0",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = casx(
        dir.path(),
        &["encounters", "export", "h.casxe", "--csv", "h.csv"],
    );
    assert!(out.status.success());
    let csv = std::fs::read_to_string(dir.path().join("h.csv")).unwrap();
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    // id 0, weight 1, hmd 0, vmd 0, relative heading 180 deg, TCA 40 s.
    assert_eq!(&row[..6], &["0", "1", "0", "0", "180", "40"]);

    // Errors exit with code 2 and say what is wrong.
    let out = casx(
        dir.path(),
        &[
            "encounters",
            "generate",
            "--model",
            "nonsense",
            "--n",
            "1",
            "--out",
            "x.casxe",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected one of llcem"));
    let out = casx(dir.path(), &["encounters", "info", "h.csv"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a casx encounter-set file"));
    let out = casx(
        dir.path(),
        &[
            "encounters",
            "generate",
            "--model",
            "llcem",
            "--n",
            "1",
            "--out",
            "x.casxe",
            "--model-dir",
            "no-such-dir",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    if !err.contains("cor_v1.txt") {
        panic!("{err}");
    }
    assert!(!dir.path().join("x.casxe").exists());
}

#[test]
fn daidalus_import() {
    let Some(path) = casx_testutil::shared_path("data/daidalus-scenarios/H1.daa") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let model = format!("daa:{}", path.display());
    let out = casx(
        dir.path(),
        &[
            "encounters",
            "generate",
            "--model",
            &model,
            "--n",
            "10",
            "--out",
            "d.casxe",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = casx(dir.path(), &["encounters", "info", "d.casxe", "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    // H1.daa has one intruder: one encounter whatever --n asks.
    assert_eq!(json["summary"]["count"], 1);
}

#[test]
fn uncorrelated_pairs_generate_and_export() {
    let Some(models) = model_dir() else { return };
    let dir = tempfile::tempdir().unwrap();
    let generate = |threads: &str, out: &str| {
        casx(
            dir.path(),
            &[
                "encounters",
                "generate",
                "--model",
                "uncor",
                "--n",
                "120",
                "--seed",
                "3",
                "--out",
                out,
                "--threads",
                threads,
                "--model-dir",
                &models,
            ],
        )
    };
    let out = generate("2", "pairs.casxe");
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("wrote 120 uncor encounters"), "{stderr}");
    // Pairing rejects candidates (VMD bins, flux-proportional headings, too close at the start).
    let rejected: u64 = stderr
        .rsplit("candidates rejected: ")
        .next()
        .and_then(|t| t.trim_end().trim_end_matches(')').parse().ok())
        .unwrap_or_else(|| panic!("no rejection count in {stderr}"));
    assert!(rejected > 0, "{stderr}");
    // Reproducible whatever the thread count.
    assert!(generate("1", "pairs1.casxe").status.success());
    assert_eq!(
        std::fs::read(dir.path().join("pairs.casxe")).unwrap(),
        std::fs::read(dir.path().join("pairs1.casxe")).unwrap()
    );
    let out = casx(
        dir.path(),
        &["encounters", "export", "pairs.casxe", "--csv", "pairs.csv"],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.path().join("pairs.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (weight, hmd, vmd) = (col("weight"), col("hmd_ft"), col("vmd_ft"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|c| c.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 120);
    for r in &rows {
        // Importance weights are positive; HMD inside the proposal's support and VMD inside
        // the outer VMD bin edges (FORMULATION 9.3).
        assert!(
            r[weight] > 0.0 && r[hmd] <= 18240.0 + 1.0 && r[vmd] <= 1500.0 + 1.0,
            "{r:?}"
        );
    }
    // The weights are not all equal (it is an importance-sampled set).
    assert!(
        rows.iter()
            .any(|r| (r[weight] - rows[0][weight]).abs() > 1e-9)
    );
}

#[test]
fn every_set_takes_a_lead_time_and_refuses_a_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    let generate = |model: &str, param: &str, out: &str| {
        casx(
            dir.path(),
            &[
                "encounters",
                "generate",
                "--model",
                model,
                "--n",
                "3",
                "--out",
                out,
                "--param",
                param,
            ],
        )
    };
    let out = generate("hovering", "tca_s=90", "h.casxe");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let info = casx(dir.path(), &["encounters", "info", "h.casxe"]);
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(
        text.contains("lead time: tca_s = 90 s; TCA at 90 s after the start, tracks 110 s long"),
        "{text}"
    );
    let json = casx(dir.path(), &["encounters", "info", "h.casxe", "--json"]);
    let value: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(value["header"]["parameters"]["tca_s"], 90);
    assert_eq!(value["summary"]["tca_s_min"], 90.0);

    // Out of range: negative, zero, inside the model's own window, absurdly long, not a number.
    for (model, bad) in [
        ("hovering", "tca_s=-5"),
        ("hovering", "tca_s=0"),
        ("headon", "tca_s=0"),
        ("llcem", "tca_s=30"),
        ("llcem-close", "tca_s=100000"),
        ("opsuit", "tca_s=soon"),
        ("uncor", "tca_s=601"),
    ] {
        let out = generate(model, bad, "bad.casxe");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{model} {bad}: {err}");
        assert!(
            err.contains("`tca_s`") && err.contains("600"),
            "{model} {bad}: {err}"
        );
        assert!(
            !dir.path().join("bad.casxe").exists(),
            "{model} {bad} wrote a file"
        );
    }
    let err =
        String::from_utf8_lossy(&generate("llcem", "tca_s=30", "bad.casxe").stderr).to_string();
    assert!(err.contains("from 40 (the model's own window"), "{err}");
    let err =
        String::from_utf8_lossy(&generate("hovering", "lead=90", "bad.casxe").stderr).to_string();
    assert!(err.contains("`lead`") && err.contains("tca_s"), "{err}");
}

/// The directory's entries (to check that a refused command left nothing behind).
fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n != "cache")
        .collect();
    names.sort();
    names
}

#[test]
fn hostile_sizes_and_values_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["--model", "headon", "--n", "18446744073709551615"],
            "--n 18446744073709551615: expected a number of encounters from 1 to 1000000000",
        ),
        (
            &["--model", "headon", "--n", "0"],
            "expected a number of encounters from 1",
        ),
        (
            &[
                "--model",
                "headon",
                "--n",
                "20",
                "--param",
                "duration_s=1e9",
            ],
            "parameter `duration_s` = 1000000000.0: expected at most 1200 s",
        ),
        (
            &[
                "--model",
                "headon",
                "--n",
                "20",
                "--param",
                "own_speed_kt=100000",
            ],
            "parameter `own_speed_kt` = 100000.0: expected a value within 0..600",
        ),
        (
            &[
                "--model",
                "crossing",
                "--n",
                "20",
                "--param",
                "altitude_ft=-100000",
            ],
            "parameter `altitude_ft` = -100000.0: expected a value within 0..60000",
        ),
        (
            &["--model", "overtake", "--n", "2", "--param", "hmd_ft=1e300"],
            "parameter `hmd_ft`",
        ),
        (
            &[
                "--model",
                "headon",
                "--n",
                "5",
                "--first",
                "18446744073709551614",
            ],
            "the last index would exceed",
        ),
        (
            &["--model", "headon", "--n", "5", "--threads", "0"],
            "--threads must be at least 1",
        ),
        // 10^9 head-on encounters are about 300 GB: more than a test machine has free.
        (
            &["--model", "headon", "--n", "1000000000"],
            "set.casxe: the set needs about",
        ),
    ];
    for (args, expected) in cases {
        let mut full = vec!["encounters", "generate", "--out", "set.casxe"];
        full.extend_from_slice(args);
        let out = casx(dir.path(), &full);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(expected), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(
            entries(dir.path()).is_empty(),
            "{args:?} left {:?}",
            entries(dir.path())
        );
    }
}

#[test]
fn outputs_that_are_not_regular_files_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir(dir.path().join("sub")).unwrap();
    for (out_path, expected) in [
        (
            "sub",
            "--out sub is a directory (expected a new path or a regular file",
        ),
        (
            "/dev/null",
            "--out /dev/null is a device (expected a new path",
        ),
        ("missing/set.casxe", "the directory missing does not exist"),
    ] {
        let out = casx(
            dir.path(),
            &[
                "encounters",
                "generate",
                "--model",
                "headon",
                "--n",
                "3",
                "--out",
                out_path,
            ],
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(expected), "{err}");
    }
    assert!(dir.path().join("sub").is_dir());
    // export: a CSV output that is a directory is refused too, before anything is written.
    let out = casx(
        dir.path(),
        &[
            "encounters",
            "generate",
            "--model",
            "headon",
            "--n",
            "3",
            "--out",
            "s.casxe",
        ],
    );
    assert!(out.status.success());
    let out = casx(
        dir.path(),
        &["encounters", "export", "s.casxe", "--csv", "sub"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr)
            .contains("--csv sub is a directory (expected a new path")
    );
    assert_eq!(entries(dir.path()), vec!["s.casxe", "sub"]);
}

#[test]
fn a_negative_hmd_is_the_intruder_on_the_right() {
    // Documented, not absurd: the sign of hmd_ft is the side of the relative motion.
    let dir = tempfile::tempdir().unwrap();
    let out = casx(
        dir.path(),
        &[
            "encounters",
            "generate",
            "--model",
            "headon",
            "--n",
            "2",
            "--param",
            "hmd_ft=-100",
            "--out",
            "s.casxe",
        ],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = casx(dir.path(), &["encounters", "info", "s.casxe", "--json"]);
    let info: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        info["header"]["parameters"]["hmd_ft"],
        serde_json::json!(-100.0)
    );
}

#[test]
fn damaged_daidalus_scenarios_are_refused_naming_file_line_and_column() {
    let Some(path) = casx_testutil::shared_path("data/daidalus-scenarios/H1.daa") else {
        return;
    };
    let good = std::fs::read_to_string(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let third_row = good.lines().nth(4).unwrap().to_string();
    let mut fields: Vec<String> = third_row.split(',').map(str::to_string).collect();
    let cases: Vec<(String, &str)> = vec![
        (
            {
                fields[1] = " NaN".into();
                good.replacen(&third_row, &fields.join(","), 1)
            },
            "bad.daa:5: DAIDALUS scenario: expected a finite number in column `lat`, found `NaN`",
        ),
        (
            {
                fields[1] = " 95".into();
                good.replacen(&third_row, &fields.join(","), 1)
            },
            "bad.daa:5: DAIDALUS scenario: expected a latitude within -90..90 deg in column `lat`, found `95`",
        ),
        (
            {
                fields[1] = third_row.split(',').nth(1).unwrap().to_string();
                fields[5] = " 1e400".into();
                good.replacen(&third_row, &fields.join(","), 1)
            },
            "bad.daa:5: DAIDALUS scenario: expected a finite number in column `vy`, found `1e400`",
        ),
        (
            format!("{good}{third_row}\n"),
            "one row per aircraft and time",
        ),
    ];
    for (text, expected) in cases {
        std::fs::write(dir.path().join("bad.daa"), text).unwrap();
        let out = casx(
            dir.path(),
            &[
                "encounters",
                "generate",
                "--model",
                "daa:bad.daa",
                "--n",
                "5",
                "--out",
                "s.casxe",
            ],
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains(expected), "{expected}: {err}");
        assert_eq!(entries(dir.path()), vec!["bad.daa"]);
    }
}
