//! Resume trusts nothing it did not write whole (issue 23), as a property of the real binary:
//! damage one random output of a finished tiny study (truncate it, flip a bit, duplicate or swap
//! a row, delete it) among its runs (and their seals), sets, tables and results, rerun the
//! study, and its results are byte-identical to the clean run's, or the rerun is refused with
//! exit 2 naming the damaged file. Never a silent wrong result.
//!
//! 8 cases in the normal test run; `CASX_RESUME_CASES=N` (scripts/fuzz.sh) runs more.

use std::path::{Path, PathBuf};
use std::process::Command;

use proptest::prelude::*;
use proptest::sample::Index;
use proptest::test_runner::{Config, TestCaseError, TestRunner};

const CASX: &str = env!("CARGO_BIN_EXE_casx");

/// One damage to one file.
#[derive(Debug, Clone)]
enum Damage {
    /// Cut the file at a point.
    Truncate(Index),
    /// Flip one bit.
    Flip(Index, u8),
    /// Write one line (or row) twice.
    Duplicate(Index),
    /// Swap two lines (rows).
    Swap(Index, Index),
    /// Remove the file.
    Delete,
}

fn damage() -> impl Strategy<Value = Damage> {
    prop_oneof![
        any::<Index>().prop_map(Damage::Truncate),
        (any::<Index>(), 0u8..8).prop_map(|(i, b)| Damage::Flip(i, b)),
        any::<Index>().prop_map(Damage::Duplicate),
        (any::<Index>(), any::<Index>()).prop_map(|(a, b)| Damage::Swap(a, b)),
        Just(Damage::Delete),
    ]
}

fn apply(path: &Path, damage: &Damage) {
    if let Damage::Delete = damage {
        std::fs::remove_file(path).unwrap();
        return;
    }
    let mut bytes = std::fs::read(path).unwrap();
    let mut lines: Vec<Vec<u8>> = bytes
        .split_inclusive(|&b| b == b'\n')
        .map(<[u8]>::to_vec)
        .collect();
    match damage {
        Damage::Truncate(i) => bytes.truncate(i.index(bytes.len())),
        Damage::Flip(i, bit) if !bytes.is_empty() => {
            let k = i.index(bytes.len());
            bytes[k] ^= 1 << bit;
        }
        Damage::Duplicate(i) if !lines.is_empty() => {
            let k = i.index(lines.len());
            let line = lines[k].clone();
            lines.insert(k, line);
            bytes = lines.concat();
        }
        Damage::Swap(a, b) if !lines.is_empty() => {
            let (a, b) = (a.index(lines.len()), b.index(lines.len()));
            lines.swap(a, b);
            bytes = lines.concat();
        }
        _ => {}
    }
    std::fs::write(path, bytes).unwrap();
}

fn study(out: &Path) -> std::process::Output {
    Command::new(CASX)
        .current_dir(casx_testutil::repo_root())
        .args(["study", "--tiny", "--seed", "1", "--threads", "1", "--out"])
        .arg(out)
        .output()
        .expect("run casx study")
}

fn files_under(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            files_under(&path, out);
        } else {
            out.push(path);
        }
    }
}

/// The outputs a rerun may reuse or rewrite: runs (and seals), sets, tables and the results.
fn damageable(root: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    for sub in ["runs", "sets", "tables"] {
        files_under(&root.join(sub), &mut files);
    }
    files.push(root.join("results.csv"));
    files
        .into_iter()
        .map(|p| p.strip_prefix(root).unwrap().to_path_buf())
        .collect()
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.path().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

#[test]
fn a_damaged_output_is_redone_or_refused_by_name() {
    if casx_testutil::encounter_model_dir().is_none() {
        return;
    }
    let cases = std::env::var("CASX_RESUME_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(8);
    let dir = tempfile::TempDir::new().unwrap();
    let clean = dir.path().join("clean");
    let output = study(&clean);
    assert!(output.status.success(), "{output:?}");
    let results = std::fs::read(clean.join("results.csv")).unwrap();
    let files = damageable(&clean);
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let case = std::sync::atomic::AtomicUsize::new(0);
    runner
        .run(&(any::<Index>(), damage()), |(which, damage)| {
            let case = case.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            let file = &files[which.index(files.len())];
            let out = dir.path().join(format!("case-{case}"));
            copy_dir(&clean, &out);
            apply(&out.join(file), &damage);
            let output = study(&out);
            let stderr = String::from_utf8_lossy(&output.stderr);
            let name = file.file_name().unwrap().to_string_lossy();
            let outcome = match output.status.code() {
                Some(0) if std::fs::read(out.join("results.csv")).unwrap() == results => Ok(()),
                Some(0) => Err(format!("{damage:?} of {}: results differ", file.display())),
                Some(2) if stderr.contains(name.as_ref()) => Ok(()),
                code => Err(format!(
                    "{damage:?} of {}: exit {code:?}, not a correct result nor a refusal naming it: {stderr}",
                    file.display()
                )),
            };
            std::fs::remove_dir_all(&out).unwrap();
            outcome.map_err(TestCaseError::fail)
        })
        .unwrap();
}

/// The cases, each on its own: the run file `llcem-eu-s.csv` with its last row cut
/// (`sed -i '$d'`), a row duplicated, two rows swapped, a value edited: all still parse, and
/// each is flown again to the clean run's results.
#[test]
fn a_run_file_that_still_parses_after_damage_is_flown_again() {
    if casx_testutil::encounter_model_dir().is_none() {
        return;
    }
    let dir = tempfile::TempDir::new().unwrap();
    let out = dir.path().join("study");
    assert!(study(&out).status.success());
    let results = std::fs::read(out.join("results.csv")).unwrap();
    let run = out.join("runs").join("llcem-eu-s.csv");
    let clean = std::fs::read_to_string(&run).unwrap();
    let lines: Vec<&str> = clean.lines().collect();
    let edited_row = {
        let mut row: Vec<String> = lines[5].split(',').map(str::to_string).collect();
        let last = row.len() - 1;
        row[last] = if row[last] == "0" {
            "1".into()
        } else {
            "0".into()
        };
        row.join(",")
    };
    let damaged = [
        ("last row cut", lines[..lines.len() - 1].join("\n") + "\n"),
        (
            "a row duplicated",
            [&lines[..4], &lines[3..]].concat().join("\n") + "\n",
        ),
        ("rows swapped", {
            let mut l = lines.clone();
            l.swap(2, 7);
            l.join("\n") + "\n"
        }),
        ("a value edited", {
            let mut l: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            l[5] = edited_row.clone();
            l.join("\n") + "\n"
        }),
    ];
    for (what, text) in damaged {
        std::fs::write(&run, text).unwrap();
        let output = study(&out);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(output.status.success(), "{what}: {stderr}");
        assert!(
            stderr.contains("llcem-eu-s.csv does not match its seal"),
            "{what}: {stderr}"
        );
        assert!(
            std::fs::read(out.join("results.csv")).unwrap() == results,
            "{what}: the results moved"
        );
        assert!(std::fs::read_to_string(&run).unwrap() == clean, "{what}");
    }
}
