//! `casx pilot-response` reproduces the paper's Table 4 and its last figure.

use std::process::{Command, Output};

const TABLE4: &str =
    "None=3.01e-3,H=8.08e-5,V=2.14e-5,S=1.32e-3,H+S=4.33e-5,V+S=1.50e-5,H+V=1.68e-5,H+V+S=1.41e-5";

fn casx(args: &[&str]) -> Output {
    let dir = tempfile::TempDir::new().unwrap();
    Command::new(env!("CARGO_BIN_EXE_casx"))
        .args(args)
        .current_dir(dir.path())
        .output()
        .expect("run casx")
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = casx(args);
    assert_eq!(
        out.status.code(),
        Some(0),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

fn probability(system: &serde_json::Value, subset: &str) -> f64 {
    system["subsets"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["subset"] == subset)
        .unwrap_or_else(|| panic!("{subset}"))["probability"]
        .as_f64()
        .unwrap()
}

#[test]
fn table4_json() {
    let v = json(&[
        "pilot-response",
        "--p-none",
        "0.1",
        "--pnmac",
        TABLE4,
        "--json",
    ]);
    assert_eq!(v["p_none"], 0.1);
    let systems = v["systems"].as_array().unwrap();
    assert_eq!(systems.len(), 2, "with and without speed");
    let (with, without) = (&systems[0], &systems[1]);
    assert_eq!(with["system"], "H+V+S");
    assert_eq!(without["system"], "H+V");
    // With speed (N = 3): 0.10 / 0.12 / 0.13 / 0.15 and 4.77e-4 (4.7736e-4 unrounded).
    assert!((probability(with, "None") - 0.10).abs() < 1e-12);
    for (subset, paper) in [
        ("H", 0.12),
        ("V", 0.12),
        ("S", 0.12),
        ("H+S", 0.13),
        ("V+S", 0.13),
        ("H+V", 0.13),
        ("H+V+S", 0.15),
    ] {
        assert!(
            (probability(with, subset) - paper).abs() < 0.005,
            "{subset}"
        );
    }
    let total = with["total_p_nmac"].as_f64().unwrap();
    assert!((total - 4.77e-4).abs() < 0.005e-4, "{total}");
    // Without speed (N = 2): 0.10 / 0.22 / 0.4675 and 3.31e-4 (3.3095e-4).
    assert!((probability(without, "H") - 0.22).abs() < 0.005);
    assert!((probability(without, "H+V") - 0.4675).abs() < 0.0001);
    assert_eq!(without["subsets"].as_array().unwrap().len(), 4);
    let total = without["total_p_nmac"].as_f64().unwrap();
    assert!((total - 3.31e-4).abs() < 0.005e-4, "{total}");
    // The figure's values at 0.1: 0.1586 with speed, 0.110 without.
    assert!((with["ratio_to_none"].as_f64().unwrap() - 0.1586).abs() < 5e-5);
    assert!((without["ratio_to_none"].as_f64().unwrap() - 0.110).abs() < 5e-4);
}

#[test]
fn subset_names_are_order_insensitive() {
    // The same model with keys written S+H, S+V, V+H, S+V+H and in another order.
    let shuffled = "S+V+H=1.41e-5,V+H=1.68e-5,S+V=1.50e-5,S+H=4.33e-5,S=1.32e-3,V=2.14e-5,H=8.08e-5,None=3.01e-3";
    let a = json(&["pilot-response", "--pnmac", TABLE4, "--json"]);
    let b = json(&["pilot-response", "--pnmac", shuffled, "--json"]);
    let total = |v: &serde_json::Value, i: usize| v["systems"][i]["total_p_nmac"].as_f64().unwrap();
    for i in 0..2 {
        assert!((total(&a, i) - total(&b, i)).abs() < 1e-18);
    }
    // Dimensions come in order of first appearance, so the names differ but the systems match.
    assert_eq!(b["systems"][0]["system"], "S+V+H");
    assert_eq!(b["systems"][1]["system"], "V+H");
}

#[test]
fn sweep_json_matches_the_figure_ends() {
    let v = json(&["pilot-response", "--pnmac", TABLE4, "--json", "--sweep"]);
    assert_eq!(v["steps"], 200);
    let curves = v["systems"].as_array().unwrap();
    let ratio = |c: usize, i: usize| curves[c]["points"][i]["ratio_to_none"].as_f64().unwrap();
    assert_eq!(curves[0]["points"].as_array().unwrap().len(), 201);
    // P_none = 0: H+V+S / None = 1.41e-5 / 3.01e-3 = 0.0047; H+V / None = 0.0056. P_none = 1: 1.
    assert!((ratio(0, 0) - 0.0047).abs() < 5e-5);
    assert!((ratio(1, 0) - 0.0056).abs() < 5e-5);
    assert!((ratio(0, 200) - 1.0).abs() < 1e-12);
    assert!((ratio(1, 20) - 0.110).abs() < 5e-4);
    let v = json(&["pilot-response", "--json", "--sweep", "--steps", "4"]);
    assert_eq!(v["systems"][0]["points"][2]["p_none"], 0.5);
}

#[test]
fn readable_table_by_default() {
    let out = casx(&["pilot-response", "--pnmac", TABLE4]);
    assert_eq!(out.status.code(), Some(0));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("P(H+V+S)") && text.contains("P(H+V)"),
        "{text}"
    );
    let total = text
        .lines()
        .find(|l| l.starts_with("Total system P(NMAC)"))
        .unwrap();
    assert!(
        total.contains("4.774e-4") && total.contains("3.310e-4"),
        "{total}"
    );
    let hs = text.lines().find(|l| l.starts_with("H+S ")).unwrap();
    assert!(
        hs.contains("0.1333") && hs.trim_end().ends_with('-'),
        "{hs}"
    );
    let sweep = casx(&["pilot-response", "--sweep", "--steps", "10"]);
    assert_eq!(sweep.status.code(), Some(0));
    let text = String::from_utf8(sweep.stdout).unwrap();
    assert_eq!(text.lines().count(), 2 + 11, "{text}");
}

#[test]
fn errors_name_the_entry_and_exit_2() {
    for (list, expected) in [
        ("None=3e-3,H=abc,V=1e-5,H+V=1e-6", "entry 1 `H=abc`"),
        ("None=3e-3,H=1e-4,V=2e-5", "no P(NMAC) for the subset H+V"),
        (
            "None=3e-3,H=1e-4,V=2e-5,H+V=1e-6,V+H=2e-6",
            "`H+V=1e-6` and `V+H=2e-6`",
        ),
        ("None=3e-3,H", "entry 1 `H`: no `=`"),
        ("None=3e-3,H=2", "not a probability"),
    ] {
        let out = casx(&["pilot-response", "--pnmac", list]);
        assert_eq!(out.status.code(), Some(2), "{list}");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(stderr.contains(expected), "{list}: {stderr}");
        assert!(stderr.contains("--pnmac"), "{stderr}");
    }
    let out = casx(&["pilot-response", "--p-none", "1.5"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("P_none = 1.5 is invalid"));
    // --steps needs --sweep (a usage error, also exit 2).
    assert_eq!(
        casx(&["pilot-response", "--steps", "5"]).status.code(),
        Some(2)
    );
}
