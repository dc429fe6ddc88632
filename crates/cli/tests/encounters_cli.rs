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
