//! `casx study --spec`: the printed built-in spec gives the plain study's bytes, and a bad spec
//! is refused before any work (exit 2), naming the key and its line.

use std::path::Path;
use std::process::{Command, Output};

const CASX: &str = env!("CARGO_BIN_EXE_casx");

fn casx(args: &[&str], dir: &Path) -> Output {
    Command::new(CASX)
        .current_dir(casx_testutil::repo_root())
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("running casx in {}: {e}", dir.display()))
}

fn spec_text(name: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let out = casx(&["study", "spec", "show", name], dir.path());
    assert!(out.status.success(), "{out:?}");
    String::from_utf8(out.stdout).unwrap()
}

#[test]
fn the_printed_tiny_spec_gives_the_plain_tiny_studys_bytes() {
    if casx_testutil::encounter_model_dir().is_none() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let spec = dir.path().join("my.toml");
    std::fs::write(&spec, spec_text("paper-tiny")).unwrap();
    let plain = dir.path().join("plain");
    let from_spec = dir.path().join("spec");
    let out = casx(
        &["study", "--tiny", "--out", plain.to_str().unwrap()],
        dir.path(),
    );
    assert!(out.status.success(), "{out:?}");
    let out = casx(
        &[
            "study",
            "--spec",
            spec.to_str().unwrap(),
            "--out",
            from_spec.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{out:?}");
    for file in [
        "results.csv",
        "heading_histograms.csv",
        "pilot_response.csv",
        "alerting_profile.csv",
    ] {
        let a = std::fs::read(plain.join(file)).unwrap();
        let b = std::fs::read(from_spec.join(file)).unwrap();
        assert!(a == b, "{file} differs between --tiny and --spec my.toml");
    }
    // A logic TOML file next to the spec, under its own tag, flown alone and with H: its rows
    // join the results and it gets its own run files.
    let logic = casx(&["logic", "show", "vertical-tiny"], dir.path());
    assert!(logic.status.success(), "{logic:?}");
    std::fs::write(dir.path().join("w.toml"), &logic.stdout).unwrap();
    let custom = spec_text("paper-tiny")
        .replace(
            "combinations = [\"none\", \"V\", \"H\", \"S\", \"V+H\", \"S+H\", \"S+V\", \"S+V+H\"]",
            "combinations = [\"none\", \"V\", \"W\", \"H\", \"W+H\", \"S\"]",
        )
        .replace("count = 300", "count = 60")
        .replace("count = 200", "count = 40")
        + "\n[[logic]]\ntag = \"W\"\ndimension = \"vertical\"\nfile = \"w.toml\"\n";
    let custom_path = dir.path().join("custom.toml");
    std::fs::write(&custom_path, custom).unwrap();
    let custom_out = dir.path().join("custom");
    let out = casx(
        &[
            "study",
            "--spec",
            custom_path.to_str().unwrap(),
            "--out",
            custom_out.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(out.status.success(), "{out:?}");
    let results = std::fs::read_to_string(custom_out.join("results.csv")).unwrap();
    let keys: Vec<String> = results
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(3).collect::<Vec<_>>().join(","))
        .collect();
    assert_eq!(keys.len(), 3 * 2 * 6, "{keys:?}");
    assert!(keys.contains(&"llcem,ee,W+H".to_string()), "{keys:?}");
    assert!(custom_out.join("runs/llcem-ee-wh.csv").is_file());
    // The same table as V's preset: the file's configuration is the preset's.
    let tables = std::fs::read_dir(custom_out.join("tables"))
        .unwrap()
        .count();
    assert_eq!(tables, 4);
    // Not the paper's set of combinations: no pilot-response model.
    assert!(!custom_out.join("pilot_response.csv").exists());
    let report = std::fs::read_to_string(custom_out.join("report.html")).unwrap();
    assert!(
        report.contains("W (vertical, file "),
        "report intro lacks W"
    );
}

#[test]
fn a_bad_spec_is_refused_before_any_work_naming_the_key_and_its_line() {
    let base = spec_text("paper-tiny");
    let line_of = |text: &str, needle: &str| {
        text[..text.rfind(needle).unwrap_or_else(|| panic!("no {needle}"))]
            .matches('\n')
            .count()
            + 1
    };
    let cases: [(&str, &str, &str, &str); 6] = [
        (
            "preset = \"speed-tiny\"",
            "preset = \"spede\"",
            "preset = \"spede\"",
            "logic[0].preset: unknown logic preset `spede`",
        ),
        (
            "model = \"hovering\"",
            "model = \"hoovering\"",
            "model = \"hoovering\"",
            "set[2].model: unknown model `hoovering`",
        ),
        (
            "\"S+V+H\"]",
            "\"S+V+H\", \"V+V\"]",
            "\"V+V\"",
            "combinations[8]: `V+V` has two vertical logics",
        ),
        (
            "roles = [\"heading_histogram\"]",
            "roles = [\"alert_rate\"]",
            "roles = [\"alert_rate\"]\n",
            "set[2].roles[0]: model `hovering` cannot serve alert_rate",
        ),
        (
            "tag = \"V\"",
            "tag = \"h\"",
            "tag = \"h\"",
            "logic[2].tag: duplicate tag `h`",
        ),
        (
            "profile_cell_nm",
            "cell_size = 2\nprofile_cell_nm",
            "cell_size",
            "unknown field `cell_size`",
        ),
    ];
    for (from, to, needle, expected) in cases {
        let dir = tempfile::tempdir().unwrap();
        let text = base.replacen(from, to, 1);
        assert_ne!(text, base, "{from}");
        // The edit's line (the last occurrence: the hovering set's roles).
        let line = line_of(&text, needle);
        let spec = dir.path().join("bad.toml");
        std::fs::write(&spec, &text).unwrap();
        let out_dir = dir.path().join("out");
        let out = casx(
            &[
                "study",
                "--spec",
                spec.to_str().unwrap(),
                "--out",
                out_dir.to_str().unwrap(),
            ],
            dir.path(),
        );
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{expected}: {stderr}");
        assert!(
            stderr.contains(&format!("bad.toml line {line}: ")) && stderr.contains(expected),
            "expected line {line} and `{expected}`: {stderr}"
        );
        assert!(!out_dir.exists(), "{expected}: work was done");
    }
}

#[test]
fn spec_show_prints_every_builtin_and_refuses_others() {
    let paper = spec_text("paper");
    assert!(paper.contains("preset = \"speed\"") && paper.contains("count = 10000"));
    assert!(spec_text("held-quick").contains("preset = \"vertical-hold-quick\""));
    let dir = tempfile::tempdir().unwrap();
    let out = casx(&["study", "spec", "show", "paperr"], dir.path());
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("no built-in spec `paperr`"));
    // --spec names the whole study.
    let out = casx(&["study", "--spec", "held", "--quick"], dir.path());
    assert_eq!(out.status.code(), Some(2));
}
