//! `casx logic`, `casx solve` and `casx policy` run as the real binary in a temporary directory.

use std::path::Path;
use std::process::{Command, Output};

fn casx(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_casx"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run casx")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

#[test]
fn logic_list_and_show() {
    let dir = tempfile::TempDir::new().unwrap();
    let out = casx(dir.path(), &["logic", "list"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let listing = text(&out.stdout);
    for name in [
        "speed",
        "speed-paper",
        "speed-tiny",
        "hcas-v6",
        "horizontal",
        "horizontal-tiny",
        "vcas-dasc",
        "vertical",
        "vertical-tiny",
    ] {
        assert!(
            listing
                .lines()
                .any(|l| l.split_whitespace().next() == Some(name)),
            "{name} missing from\n{listing}"
        );
    }
    let out = casx(dir.path(), &["logic", "show", "vcas-dasc"]);
    assert_eq!(out.status.code(), Some(0));
    // The shown text is a valid configuration equal to the preset.
    let shown = text(&out.stdout);
    assert!(shown.starts_with('#'), "commented TOML");
    let config = casx_logics::LogicConfig::from_toml_str(&shown, "shown").unwrap();
    assert_eq!(
        config,
        casx_logics::presets::preset_config("vcas-dasc").unwrap()
    );
    let out = casx(dir.path(), &["logic", "show", "hcas-v7"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("unknown logic preset `hcas-v7`"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn solve_a_preset_and_an_edited_file_then_query_the_policy() {
    let dir = tempfile::TempDir::new().unwrap();
    let out = casx(
        dir.path(),
        &[
            "solve",
            "--logic",
            "horizontal-tiny",
            "--out",
            "h.casxq",
            "--threads",
            "2",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let summary = text(&out.stdout);
    for word in [
        "states",
        "actions",
        "layers",
        "s wall",
        "updates/s",
        "peak memory",
    ] {
        assert!(summary.contains(word), "`{word}` missing from {summary}");
    }
    assert!(dir.path().join("h.casxq").is_file());
    // The table knows its logic.
    let logic = casx_logics::OnlineLogic::open(&dir.path().join("h.casxq")).unwrap();
    assert_eq!(logic.dimension(), casx_logics::Dimension::Horizontal);
    assert_eq!(logic.config().name(), "horizontal-tiny");

    // An edited configuration file solves too, and records its own name.
    let text_toml = casx_logics::presets::preset("vertical-tiny")
        .unwrap()
        .toml
        .replace("name = \"vertical-tiny\"", "name = \"my-vertical\"");
    std::fs::write(dir.path().join("my.toml"), text_toml).unwrap();
    let out = casx(
        dir.path(),
        &["solve", "--logic", "my.toml", "--out", "v.casxq"],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("my-vertical"));

    // Horizontal policy: far traffic COC; a close co-altitude head-on turns.
    std::fs::write(
        dir.path().join("in.csv"),
        "r_ft,theta_rad,psi_rad,v_own_fps,v_int_fps,tau_s,prev_adv\n16000,0.5,3.14159,200,200,0,COC\n4000,0.1,-3.04159,200,200,0,COC\n",
    )
    .unwrap();
    let out = casx(
        dir.path(),
        &[
            "policy", "--table", "h.casxq", "--states", "in.csv", "--out", "out.csv",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(dir.path().join("out.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "r_ft,theta_rad,psi_rad,v_own_fps,v_int_fps,tau_s,prev_adv,advisory,q_COC,q_WL,q_WR,q_SL,q_SR"
    );
    let far: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(far[7], "COC");
    let head_on: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert!(
        ["WL", "WR", "SL", "SR"].contains(&head_on[7]),
        "{head_on:?}"
    );
    assert!(lines.next().is_none());

    // The table's `[online]` settings apply: an alert threshold no Q gain reaches keeps a first
    // alert at COC, but not a continued advisory; `--raw` is the table's own argmax. The online
    // settings do not enter the table hash, so the edited logic's table is the same solve.
    let with_threshold = casx_logics::presets::preset("horizontal-tiny")
        .unwrap()
        .toml
        .to_string()
        + "\n[online]\nalert_threshold = 1e9\n";
    std::fs::write(dir.path().join("ht.toml"), with_threshold).unwrap();
    let out = casx(
        dir.path(),
        &["solve", "--logic", "ht.toml", "--out", "ht.casxq"],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let thresholded = casx_logics::OnlineLogic::open(&dir.path().join("ht.casxq")).unwrap();
    assert_eq!(thresholded.table().logic_hash(), logic.table().logic_hash());
    assert_eq!(thresholded.online().alert_threshold, 1e9);
    let turn = head_on[7];
    std::fs::write(
        dir.path().join("tin.csv"),
        format!(
            "r_ft,theta_rad,psi_rad,v_own_fps,v_int_fps,tau_s,prev_adv\n4000,0.1,-3.04159,200,200,0,COC\n4000,0.1,-3.04159,200,200,0,{turn}\n"
        ),
    )
    .unwrap();
    let advisories = |extra: &[&str]| {
        let mut args = vec![
            "policy", "--table", "ht.casxq", "--states", "tin.csv", "--out", "tout.csv",
        ];
        args.extend_from_slice(extra);
        let out = casx(dir.path(), &args);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        std::fs::read_to_string(dir.path().join("tout.csv"))
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').nth(7).unwrap().to_string())
            .collect::<Vec<_>>()
    };
    let (online, raw) = (advisories(&[]), advisories(&["--raw"]));
    assert_eq!((online[0].as_str(), raw[0].as_str()), ("COC", turn));
    assert!(online[1] == raw[1] && raw[1] != "COC", "{online:?} {raw:?}");

    // Vertical policy columns.
    std::fs::write(
        dir.path().join("vin.csv"),
        "h_ft,v_own_fps,v_int_fps,tau_s,prev_adv\n4000,0,0,20,COC\n0,0,0,10,COC\n",
    )
    .unwrap();
    let out = casx(
        dir.path(),
        &[
            "policy", "--table", "v.casxq", "--states", "vin.csv", "--out", "vout.csv",
        ],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let csv = std::fs::read_to_string(dir.path().join("vout.csv")).unwrap();
    let rows: Vec<Vec<&str>> = csv.lines().map(|l| l.split(',').collect()).collect();
    assert_eq!(rows[0][5], "advisory");
    assert_eq!(rows[0].len(), 6 + 9);
    assert_eq!(rows[1][5], "COC");
    assert!(
        !["COC", "DNC", "DND"].contains(&rows[2][5]),
        "co-altitude: {:?}",
        rows[2]
    );

    // Bad rows are reported by line number and nothing is written.
    std::fs::write(
        dir.path().join("bad.csv"),
        "r_ft,theta_rad,psi_rad,v_own_fps,v_int_fps,tau_s,prev_adv\n1000,0,0,200,200,0,COC\n-5,0,0,200,200,0,COC\n1000,0,0,200,200,0,XX\n1000,abc,0,200,200,0,COC\n",
    )
    .unwrap();
    let out = casx(
        dir.path(),
        &[
            "policy",
            "--table",
            "h.casxq",
            "--states",
            "bad.csv",
            "--out",
            "bad_out.csv",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("line 3") && err.contains("r_ft must be >= 0"),
        "{err}"
    );
    assert!(err.contains("line 4") && err.contains("`XX`"), "{err}");
    assert!(err.contains("line 5") && err.contains("`abc`"), "{err}");
    assert!(!dir.path().join("bad_out.csv").exists());
    // A missing column is named.
    std::fs::write(dir.path().join("cols.csv"), "r_ft,theta_rad\n1,2\n").unwrap();
    let out = casx(
        dir.path(),
        &[
            "policy", "--table", "h.casxq", "--states", "cols.csv", "--out", "c.csv",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("missing column `psi_rad`"),
        "{}",
        text(&out.stderr)
    );
}

#[test]
fn solve_refuses_what_does_not_fit_and_bad_configs() {
    let dir = tempfile::TempDir::new().unwrap();
    let out = casx(
        dir.path(),
        &[
            "solve",
            "--logic",
            "speed-paper",
            "--out",
            "p.casxq",
            "--max-memory",
            "4",
        ],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(
        err.contains("memory estimate") && err.contains("GiB") && err.contains("speed-paper"),
        "{err}"
    );
    assert!(!dir.path().join("p.casxq").exists());
    std::fs::write(
        dir.path().join("bad.toml"),
        "kind = \"horizontal\"\nname = \"x\"\n",
    )
    .unwrap();
    let out = casx(
        dir.path(),
        &["solve", "--logic", "bad.toml", "--out", "x.casxq"],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        text(&out.stderr).contains("bad.toml"),
        "{}",
        text(&out.stderr)
    );
}

/// `casx policy` on a speed table with the similar-speed blend: each row's Q values are the
/// online logic's own lookup of that state (`OnlineLogic::state_q`), and `--raw` is the plain
/// interpolation, which differs between intruder-speed cut points.
#[test]
fn policy_uses_the_similar_speed_blend_of_the_table() {
    let dir = tempfile::TempDir::new().unwrap();
    let toml = casx_logics::presets::preset("speed-tiny")
        .unwrap()
        .toml
        .to_string()
        + "\n[online]\nsimilar_intruder_speeds = true\n";
    std::fs::write(dir.path().join("s.toml"), toml).unwrap();
    let out = casx(
        dir.path(),
        &["solve", "--logic", "s.toml", "--out", "s.casxq"],
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let logic = casx_logics::OnlineLogic::open(&dir.path().join("s.casxq")).unwrap();
    assert!(logic.online().similar_intruder_speeds);
    let cuts = logic.table().state_grid().axes()[4]
        .cuts()
        .unwrap()
        .to_vec();
    let (lo, hi) = cuts
        .windows(2)
        .map(|w| (w[0], w[1]))
        .find(|&(lo, _)| lo > 0.0)
        .expect("two positive intruder-speed cut points");
    let state = casx_logics::RelativeState {
        r_ft: 6000.0,
        theta_rad: 0.4,
        psi_rad: -2.0,
        v_own_fps: 120.0,
        v_int_fps: lo + 0.25 * (hi - lo),
        ..Default::default()
    };
    let mut expected = vec![0.0; logic.n_actions()];
    assert!(logic.state_q(&state, 0, 0.0, &mut expected));
    std::fs::write(
        dir.path().join("in.csv"),
        format!(
            "r_ft,theta_rad,psi_rad,v_own_fps,v_int_fps,tau_s,prev_adv\n{},{},{},{},{},0,COC\n",
            state.r_ft, state.theta_rad, state.psi_rad, state.v_own_fps, state.v_int_fps
        ),
    )
    .unwrap();
    let q_columns = |extra: &[&str]| {
        let mut args = vec![
            "policy", "--table", "s.casxq", "--states", "in.csv", "--out", "out.csv",
        ];
        args.extend_from_slice(extra);
        let out = casx(dir.path(), &args);
        assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
        let csv = std::fs::read_to_string(dir.path().join("out.csv")).unwrap();
        let row = csv.lines().nth(1).unwrap().to_string();
        row.split(',')
            .skip(8)
            .map(|x| x.parse::<f64>().unwrap())
            .collect::<Vec<_>>()
    };
    assert_eq!(q_columns(&[]), expected);
    let raw = q_columns(&["--raw"]);
    assert_eq!(raw.len(), expected.len());
    assert!(
        raw.iter().zip(&expected).any(|(a, b)| (a - b).abs() > 1e-9),
        "raw {raw:?} equals the blend {expected:?}"
    );
}
