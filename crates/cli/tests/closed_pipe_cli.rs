//! A closed pipe (`casx ... | head -1`, issue 23): the real binary with stdout or stderr a pipe
//! whose read end is closed before it writes. A closed stdout ends the command quietly with exit
//! 141 (what a shell reports for SIGPIPE); a closed stderr drops the notes and progress lines and
//! the work goes on. Never a panic (exit 101), never a partial output file.

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};

const CASX: &str = env!("CARGO_BIN_EXE_casx");

/// Which of the child's streams is a pipe closed before it writes (the other is read whole).
#[derive(Clone, Copy, Debug)]
enum Closed {
    Stdout,
    Stderr,
    Both,
}

/// A pipe whose read end is already closed: every write to it fails with EPIPE.
fn closed_pipe() -> Stdio {
    let (reader, writer) = std::io::pipe().expect("a pipe");
    drop(reader);
    Stdio::from(writer)
}

/// Runs casx with the `closed` stream(s) a pipe whose read end is closed before it starts;
/// returns the exit code and what it wrote on the open stream.
fn run_closed(args: &[&str], closed: Closed) -> (Option<i32>, String) {
    let (stdout, stderr) = match closed {
        Closed::Stdout => (closed_pipe(), Stdio::piped()),
        Closed::Stderr => (Stdio::piped(), closed_pipe()),
        Closed::Both => (closed_pipe(), closed_pipe()),
    };
    let mut child = Command::new(CASX)
        .current_dir(casx_testutil::repo_root())
        .args(args)
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr)
        .spawn()
        .expect("run casx");
    let mut text = String::new();
    if let Some(mut open) = child.stdout.take() {
        open.read_to_string(&mut text).expect("read stdout");
    }
    if let Some(mut open) = child.stderr.take() {
        open.read_to_string(&mut text).expect("read stderr");
    }
    let status = child.wait().expect("wait for casx");
    (status.code(), text)
}

fn no_temporary_files(dir: &Path) {
    for entry in walk(dir) {
        let name = entry.file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            !name.contains(".tmp") && !name.starts_with('.'),
            "a partial or temporary file is left: {}",
            entry.display()
        );
    }
}

fn walk(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            out.extend(walk(&path));
        } else {
            out.push(path);
        }
    }
    out
}

#[test]
fn a_closed_stdout_ends_a_printing_command_quietly() {
    for args in [
        vec!["logic", "list"],
        vec!["logic", "show", "hcas-v6"],
        vec!["pilot-response", "--sweep"],
    ] {
        let (code, stderr) = run_closed(&args, Closed::Stdout);
        assert_eq!(code, Some(141), "casx {args:?}: {stderr}");
        assert!(stderr.is_empty(), "casx {args:?} wrote on stderr: {stderr}");
    }
}

#[test]
fn a_study_with_both_streams_closed_still_finishes() {
    if casx_testutil::encounter_model_dir().is_none() {
        return;
    }
    let dir = tempfile::TempDir::new().unwrap();
    let out = dir.path().join("study");
    let out_arg = out.to_str().unwrap();
    let args = ["study", "--tiny", "--seed", "1", "--out", out_arg];
    let (code, _) = run_closed(&args, Closed::Both);
    // Progress lines go nowhere, the work goes on; the summary on the closed stdout is the end.
    assert_eq!(code, Some(141));
    assert!(
        out.join("results.csv").is_file(),
        "the study stopped part-way"
    );
    no_temporary_files(&out);
    // The same results as a study that could print.
    let clean = dir.path().join("clean");
    let status = Command::new(CASX)
        .current_dir(casx_testutil::repo_root())
        .args(["study", "--tiny", "--seed", "1", "--out"])
        .arg(&clean)
        .output()
        .unwrap();
    assert!(status.status.success());
    assert!(
        std::fs::read(out.join("results.csv")).unwrap()
            == std::fs::read(clean.join("results.csv")).unwrap()
    );
    // A closed stderr alone: the study prints its summary and exits 0.
    let again = dir.path().join("again");
    let again_arg = again.to_str().unwrap();
    let args = ["study", "--tiny", "--seed", "1", "--out", again_arg];
    let (code, stdout) = run_closed(&args, Closed::Stderr);
    assert_eq!(code, Some(0), "{stdout}");
    assert!(stdout.contains("study done"), "{stdout}");
}

#[test]
fn a_sweep_with_a_closed_stdout_ends_quietly_and_leaves_whole_files() {
    let Some(model_dir) = casx_testutil::encounter_model_dir() else {
        return;
    };
    let dir = tempfile::TempDir::new().unwrap();
    let out = dir.path().join("sweep");
    let args = [
        "sweep",
        "--logic",
        "horizontal-tiny",
        "--vary",
        "online.alert_threshold=0,0.02",
        "--sets",
        "llcem:50,opsuit:50",
        "--bootstrap-resamples",
        "20",
        "--model-dir",
        model_dir.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    let (code, stderr) = run_closed(&args, Closed::Stdout);
    assert_eq!(code, Some(141), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(out.join("sweep.html").is_file(), "{stderr}");
    no_temporary_files(&out);
}
