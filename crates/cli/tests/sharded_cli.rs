//! The sharded solve through the real binary: bitwise equal to the in-memory solve for N = 1, 2,
//! 3 and 7 shards, a killed worker rerun, and the errors on bad input (each names the file, and
//! nothing partial is assembled).

use std::path::Path;
use std::process::{Command, Output};

fn casx(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_casx"))
        .args(args)
        .output()
        .expect("run casx")
}

fn ok(args: &[&str]) -> Output {
    let out = casx(args);
    assert!(
        out.status.success(),
        "casx {args:?} failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// The error text of a failing run.
fn fails(args: &[&str]) -> String {
    let out = casx(args);
    assert!(!out.status.success(), "casx {args:?} should have failed");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn in_memory(logic: &str, dir: &Path) -> Vec<u8> {
    let out = dir.join(format!("{logic}-memory.casxq"));
    ok(&[
        "solve",
        "--logic",
        logic,
        "--out",
        s(&out),
        "--threads",
        "2",
    ]);
    std::fs::read(out).unwrap()
}

fn sharded(logic: &str, n: usize, dir: &Path) -> Vec<u8> {
    let work = dir.join(format!("{logic}-work-{n}"));
    let out = dir.join(format!("{logic}-sharded-{n}.casxq"));
    ok(&[
        "solve",
        "--logic",
        logic,
        "--work",
        s(&work),
        "--shards",
        &n.to_string(),
        "--out",
        s(&out),
        "--threads",
        "2",
    ]);
    std::fs::read(out).unwrap()
}

#[test]
fn sharded_tiny_presets_equal_the_in_memory_solve_bitwise() {
    let dir = tempfile::TempDir::new().unwrap();
    for logic in ["horizontal-tiny", "vertical-tiny"] {
        let reference = in_memory(logic, dir.path());
        for n in [1, 2, 3, 7] {
            assert!(
                sharded(logic, n, dir.path()) == reference,
                "{logic}: the table of {n} shards differs from the in-memory solve"
            );
        }
    }
    let reference = in_memory("speed-tiny", dir.path());
    assert!(sharded("speed-tiny", 3, dir.path()) == reference);
}

#[test]
fn sharded_quick_preset_equals_the_in_memory_solve_bitwise() {
    let dir = tempfile::TempDir::new().unwrap();
    let reference = in_memory("vertical-quick", dir.path());
    assert!(sharded("vertical-quick", 7, dir.path()) == reference);
}

#[test]
fn a_killed_worker_is_rerun_and_bad_input_is_refused_naming_the_file() {
    let dir = tempfile::TempDir::new().unwrap();
    let logic = "horizontal-tiny";
    let reference = in_memory(logic, dir.path());
    let work = dir.path().join("work");
    let out = dir.path().join("out.casxq");
    // horizontal-tiny: 10 warm-up iterations and 21 tau layers.
    let steps = 31;

    // Bad shard indices.
    for bad in ["3/3", "0/0", "x/2"] {
        let err = fails(&[
            "solve",
            "--logic",
            logic,
            "--shard",
            bad,
            "--layer",
            "0",
            "--work",
            s(&work),
        ]);
        assert!(err.contains("--shard"), "{err}");
    }
    let err = fails(&[
        "solve",
        "--logic",
        logic,
        "--shard",
        "0/2",
        "--layer",
        "31",
        "--work",
        s(&work),
    ]);
    assert!(err.contains("31 steps") || err.contains("step 31"), "{err}");

    // A worker of step 1 before step 0 is complete.
    ok(&[
        "solve",
        "--logic",
        logic,
        "--shard",
        "0/2",
        "--layer",
        "0",
        "--work",
        s(&work),
    ]);
    let err = fails(&[
        "solve",
        "--logic",
        logic,
        "--shard",
        "0/2",
        "--layer",
        "1",
        "--work",
        s(&work),
    ]);
    assert!(err.contains("shard-0001-of-0002.done"), "{err}");
    // Another shard count in a started step.
    let err = fails(&[
        "solve",
        "--logic",
        logic,
        "--shard",
        "1/3",
        "--layer",
        "0",
        "--work",
        s(&work),
    ]);
    assert!(err.contains("shard-0000-of-0002.done"), "{err}");
    // The work directory of another logic.
    let err = fails(&[
        "solve",
        "--logic",
        "vertical-tiny",
        "--shard",
        "0/2",
        "--layer",
        "0",
        "--work",
        s(&work),
    ]);
    assert!(err.contains("manifest.txt"), "{err}");
    ok(&[
        "solve",
        "--logic",
        logic,
        "--shard",
        "1/2",
        "--layer",
        "0",
        "--work",
        s(&work),
    ]);

    let values = |step: usize| work.join(format!("step-{step:04}/values.f64"));
    let marker =
        |step: usize, i: usize| work.join(format!("step-{step:04}/shard-{i:04}-of-0002.done"));
    let between = |step: usize| {
        if step == 12 {
            // A worker killed while writing: its bytes are partly garbage and it left no marker.
            let mut bytes = std::fs::read(values(step)).unwrap();
            for b in &mut bytes[..4096] {
                *b = 0xa5;
            }
            std::fs::write(values(step), bytes).unwrap();
            std::fs::remove_file(marker(step, 0)).unwrap();
            let err = fails(&[
                "solve",
                "--logic",
                logic,
                "--assemble",
                "--work",
                s(&work),
                "--out",
                s(&out),
            ]);
            assert!(err.contains("shard-0000-of-0002.done"), "{err}");
            assert!(!out.exists(), "nothing partial is assembled");
            // Rerun the killed shard.
            ok(&[
                "solve",
                "--logic",
                logic,
                "--shard",
                "0/2",
                "--layer",
                &step.to_string(),
                "--work",
                s(&work),
            ]);
        }
    };
    for step in 1..steps {
        for i in 0..2 {
            ok(&[
                "solve",
                "--logic",
                logic,
                "--shard",
                &format!("{i}/2"),
                "--layer",
                &step.to_string(),
                "--work",
                s(&work),
                "--threads",
                "1",
            ]);
        }
        between(step);
    }
    ok(&[
        "solve",
        "--logic",
        logic,
        "--assemble",
        "--work",
        s(&work),
        "--out",
        s(&out),
    ]);
    assert!(std::fs::read(&out).unwrap() == reference, "after the rerun");

    // Rerunning a finished shard recomputes it and finds the same bytes.
    let again = ok(&[
        "solve",
        "--logic",
        logic,
        "--shard",
        "1/2",
        "--layer",
        "20",
        "--work",
        s(&work),
    ]);
    assert!(String::from_utf8_lossy(&again.stdout).contains("the same bytes"));

    // A layer solved twice with different bytes (here: a marker from another solve).
    let m = marker(20, 1);
    let text = std::fs::read_to_string(&m).unwrap();
    let line = text
        .lines()
        .find(|l| l.starts_with("values_crc32"))
        .unwrap();
    std::fs::write(&m, text.replace(line, "values_crc32 = 0x00000001")).unwrap();
    let err = fails(&[
        "solve",
        "--logic",
        logic,
        "--shard",
        "1/2",
        "--layer",
        "20",
        "--work",
        s(&work),
    ]);
    assert!(
        err.contains("shard-0001-of-0002.done") && err.contains("different bytes"),
        "{err}"
    );
    // ... which the assembly also refuses (the CRC no longer matches the file).
    let out2 = dir.path().join("out2.casxq");
    let err = fails(&[
        "solve",
        "--logic",
        logic,
        "--assemble",
        "--work",
        s(&work),
        "--out",
        s(&out2),
    ]);
    assert!(
        err.contains("step-0020") && err.contains("corrupted"),
        "{err}"
    );
    assert!(!out2.exists());
    std::fs::write(&m, &text).unwrap();

    // A corrupted Q file and a truncated one.
    let q = work.join("step-0030/q.f32");
    let good = std::fs::read(&q).unwrap();
    let mut bad = good.clone();
    bad[100] ^= 1;
    std::fs::write(&q, &bad).unwrap();
    let err = fails(&[
        "solve",
        "--logic",
        logic,
        "--assemble",
        "--work",
        s(&work),
        "--out",
        s(&out2),
    ]);
    assert!(
        err.contains("step-0030/q.f32") && err.contains("corrupted"),
        "{err}"
    );
    std::fs::write(&q, &good[..good.len() - 4]).unwrap();
    let err = fails(&[
        "solve",
        "--logic",
        logic,
        "--assemble",
        "--work",
        s(&work),
        "--out",
        s(&out2),
    ]);
    assert!(
        err.contains("step-0030/q.f32") && err.contains("bytes, expected"),
        "{err}"
    );
    // A missing layer file.
    std::fs::remove_file(&q).unwrap();
    let err = fails(&[
        "solve",
        "--logic",
        logic,
        "--assemble",
        "--work",
        s(&work),
        "--out",
        s(&out2),
    ]);
    assert!(err.contains("step-0030/q.f32"), "{err}");
    assert!(!out2.exists(), "nothing partial is assembled");
}

#[test]
fn plan_reports_memory_disk_and_time_from_measured_backups() {
    let out = ok(&[
        "solve",
        "--logic",
        "speed-tiny",
        "--plan",
        "--shards",
        "4",
        "--threads",
        "1",
        "--sample-chunks",
        "2",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "15 steps",
        "measured: 2 chunks",
        "memory per worker",
        "disk: work directory",
        "core-hours",
        "4 workers x 1 threads",
        "rows cache (--rows-cache, node-local scratch)",
        "GiB per worker at 4 shards",
    ] {
        assert!(text.contains(want), "missing `{want}` in:\n{text}");
    }
}

#[test]
fn another_configuration_of_the_same_logic_is_refused_naming_the_manifest() {
    let dir = tempfile::TempDir::new().unwrap();
    let work = dir.path().join("work");
    let out = dir.path().join("out.casxq");
    let logic = "horizontal-tiny";
    ok(&[
        "solve",
        "--logic",
        logic,
        "--shard",
        "0/1",
        "--layer",
        "0",
        "--work",
        s(&work),
    ]);
    // The same logic name and grid, another intruder model: another configuration hash.
    let shown = ok(&["logic", "show", logic]);
    let text = String::from_utf8_lossy(&shown.stdout).replace(
        "probabilities = [0.34, 0.33, 0.33]",
        "probabilities = [0.5, 0.25, 0.25]",
    );
    assert!(
        text.contains("[0.5, 0.25, 0.25]"),
        "the preset changed: {text}"
    );
    let other = dir.path().join("other.toml");
    std::fs::write(&other, text).unwrap();
    for args in [
        vec!["--shard", "0/1", "--layer", "0", "--work", s(&work)],
        vec!["--assemble", "--work", s(&work), "--out", s(&out)],
        vec!["--clean", "--work", s(&work)],
    ] {
        let mut all = vec!["solve", "--logic", s(&other)];
        all.extend(args);
        let err = fails(&all);
        assert!(
            err.contains("manifest.txt") && err.contains("logic_hash"),
            "{err}"
        );
    }
    assert!(!out.exists(), "nothing partial is assembled");
    assert!(
        work.join("step-0000/values.f64").exists(),
        "nothing removed"
    );
}

#[test]
fn clean_removes_the_values_no_longer_needed_then_every_step() {
    let dir = tempfile::TempDir::new().unwrap();
    let logic = "horizontal-tiny";
    let reference = in_memory(logic, dir.path());
    let work = dir.path().join("work");
    let out = dir.path().join("sharded.casxq");
    // horizontal-tiny: 31 steps.
    ok(&[
        "solve",
        "--logic",
        logic,
        "--work",
        s(&work),
        "--shards",
        "2",
        "--out",
        s(&out),
        "--threads",
        "1",
    ]);
    // Step 5 is started again (its directory removed): step 4 keeps its values (step 5 needs
    // them), and so does the last step; step 6 has read step 5's before.
    std::fs::remove_dir_all(work.join("step-0005")).unwrap();
    let cleaned = ok(&["solve", "--logic", logic, "--work", s(&work), "--clean"]);
    let text = String::from_utf8_lossy(&cleaned.stdout);
    assert!(text.contains("removed 28 values files"), "{text}");
    let values = |step: usize| work.join(format!("step-{step:04}/values.f64"));
    for step in 0..31 {
        let kept = step == 4 || step == 30;
        assert_eq!(values(step).exists(), kept, "step {step}");
    }
    // A worker that needs removed values fails naming the note.
    let err = fails(&[
        "solve",
        "--logic",
        logic,
        "--shard",
        "0/2",
        "--layer",
        "4",
        "--work",
        s(&work),
    ]);
    assert!(err.contains("step-0003/values.removed"), "{err}");
    // Step 5 again, then the assembly from the cleaned directory equals the in-memory table.
    for i in 0..2 {
        ok(&[
            "solve",
            "--logic",
            logic,
            "--shard",
            &format!("{i}/2"),
            "--layer",
            "5",
            "--work",
            s(&work),
        ]);
    }
    let again = dir.path().join("again.casxq");
    ok(&[
        "solve",
        "--logic",
        logic,
        "--assemble",
        "--work",
        s(&work),
        "--out",
        s(&again),
        "--clean",
    ]);
    assert!(std::fs::read(&again).unwrap() == reference);
    assert!(std::fs::read(&out).unwrap() == reference);
    for step in 0..31 {
        assert!(
            !work.join(format!("step-{step:04}")).exists(),
            "step {step}"
        );
    }
    assert!(work.join("manifest.txt").exists());
}

fn sharded_cached(logic: &str, n: usize, work: &Path, rows: &Path, out: &Path) -> Vec<u8> {
    ok(&[
        "solve",
        "--logic",
        logic,
        "--work",
        s(work),
        "--shards",
        &n.to_string(),
        "--rows-cache",
        s(rows),
        "--out",
        s(out),
        "--threads",
        "2",
    ]);
    std::fs::read(out).unwrap()
}

/// The rows caches of shard `index` of `count` in `rows`
/// (`shard-IIII-of-NNNN-HHHHHHHHHHHHHHHH.rows`, one per solve), sorted.
fn cache_files(rows: &Path, index: usize, count: usize) -> Vec<std::path::PathBuf> {
    let prefix = format!("shard-{index:04}-of-{count:04}-");
    let mut files: Vec<_> = std::fs::read_dir(rows)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            let name = p.file_name().unwrap().to_str().unwrap();
            name.strip_prefix(&prefix)
                .and_then(|rest| rest.strip_suffix(".rows"))
                .is_some_and(|hash| hash.len() == 16 && hash.bytes().all(|b| b.is_ascii_hexdigit()))
        })
        .collect();
    files.sort();
    files
}

#[test]
fn a_rows_cache_gives_the_in_memory_table_bitwise_built_or_preexisting() {
    let dir = tempfile::TempDir::new().unwrap();
    let d = dir.path();
    // One cache directory for every solve: each file is named by its solve's key.
    let rows = d.join("rows");
    for (l, logic) in ["horizontal-tiny", "vertical-tiny"].into_iter().enumerate() {
        let reference = in_memory(logic, d);
        for n in [1, 2, 3, 7] {
            // Step 0 writes every shard's cache, the later steps read it.
            let out = d.join(format!("{logic}-cached-{n}.casxq"));
            let work = d.join(format!("{logic}-cached-work-{n}"));
            assert!(
                sharded_cached(logic, n, &work, &rows, &out) == reference,
                "{logic}: {n} shards with a rows cache differ from the in-memory solve"
            );
            for index in 0..n {
                assert_eq!(
                    cache_files(&rows, index, n).len(),
                    l + 1,
                    "{logic}: the caches of shard {index}/{n} (one per logic)"
                );
            }
            // A fresh work directory with the caches already there: every step reads them.
            let out = d.join(format!("{logic}-preexisting-{n}.casxq"));
            let work = d.join(format!("{logic}-preexisting-work-{n}"));
            assert!(
                sharded_cached(logic, n, &work, &rows, &out) == reference,
                "{logic}: {n} shards from a pre-existing rows cache differ from the in-memory solve"
            );
        }
    }
    // Every solve's caches side by side, and nothing else (no temporary left behind).
    assert_eq!(
        std::fs::read_dir(&rows).unwrap().count(),
        2 * (1 + 2 + 3 + 7)
    );
}

#[test]
fn a_worker_writes_its_rows_cache_once_then_reads_it() {
    let dir = tempfile::TempDir::new().unwrap();
    let (work, rows) = (dir.path().join("work"), dir.path().join("rows"));
    let worker = |step: usize, shard: &str| {
        let out = ok(&[
            "solve",
            "--logic",
            "vertical-tiny",
            "--shard",
            shard,
            "--layer",
            &step.to_string(),
            "--work",
            s(&work),
            "--rows-cache",
            s(&rows),
            "--threads",
            "2",
        ]);
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    for shard in ["0/2", "1/2"] {
        assert!(worker(0, shard).contains("rows cache written"));
    }
    for shard in ["0/2", "1/2"] {
        let text = worker(1, shard);
        assert!(text.contains("rows read from the rows cache"), "{text}");
    }
}

#[test]
fn solves_share_a_rows_cache_directory_and_a_corrupt_or_foreign_file_is_refused() {
    let dir = tempfile::TempDir::new().unwrap();
    let d = dir.path();
    let rows = d.join("rows");
    let logic = "horizontal-tiny";
    sharded_cached(logic, 2, &d.join("work-2"), &rows, &d.join("t2.casxq"));
    let two: Vec<_> = (0..2)
        .map(|i| {
            let files = cache_files(&rows, i, 2);
            assert_eq!(files.len(), 1, "{files:?}");
            files[0].clone()
        })
        .collect();
    let bytes_of_two: Vec<Vec<u8>> = two.iter().map(|f| std::fs::read(f).unwrap()).collect();
    let worker = |logic: &str, work: &Path, shard: &str| {
        vec![
            "solve".to_string(),
            "--logic".into(),
            logic.into(),
            "--shard".into(),
            shard.into(),
            "--layer".into(),
            "0".into(),
            "--work".into(),
            s(work).into(),
            "--rows-cache".into(),
            s(&rows).into(),
        ]
    };
    let run_ok = |args: Vec<String>| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        String::from_utf8_lossy(&ok(&args).stdout).into_owned()
    };
    let run_fails = |args: Vec<String>| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        fails(&args)
    };
    // Another shard count and another logic, same directory: each writes a file of its own.
    let text = run_ok(worker(logic, &d.join("work-3"), "0/3"));
    assert!(text.contains("rows cache written to"), "{text}");
    let three = cache_files(&rows, 0, 3);
    assert_eq!(three.len(), 1, "{three:?}");
    assert!(text.contains(s(&three[0])), "{text}");
    let text = run_ok(worker("vertical-tiny", &d.join("work-v"), "0/2"));
    assert!(text.contains("rows cache written to"), "{text}");
    assert_eq!(cache_files(&rows, 0, 2).len(), 2);
    // The 2-shard files are untouched, and still read.
    for (file, bytes) in two.iter().zip(&bytes_of_two) {
        assert!(&std::fs::read(file).unwrap() == bytes, "{}", file.display());
    }
    let text = run_ok(worker(logic, &d.join("work-2b"), "1/2"));
    assert!(text.contains("rows read from the rows cache"), "{text}");
    assert!(text.contains(s(&two[1])), "{text}");

    // A file of another key at this worker's name (copied by hand): refused, naming the file
    // and the field.
    std::fs::copy(&two[0], &three[0]).unwrap();
    let e = run_fails(worker(logic, &d.join("work-3b"), "0/3"));
    assert!(e.contains(s(&three[0])), "{e}");
    assert!(e.contains("a rows cache of another solve"), "{e}");
    assert!(e.contains("shard count is 2, this worker expects 3"), "{e}");

    // A flipped byte in a shard's rows: in the first chunk's corners (its record starts where
    // the index's first entry, after the 160-byte header, says; 48 bytes of record header).
    let file = &two[1];
    let mut bytes = bytes_of_two[1].clone();
    let first = u64::from_le_bytes(bytes[160..168].try_into().unwrap()) as usize;
    let at = first + 48 + 4 * 300;
    bytes[at] ^= 0x10;
    std::fs::write(file, &bytes).unwrap();
    let e = run_fails(worker(logic, &d.join("work-corrupt"), "1/2"));
    assert!(
        e.contains(s(file)) && e.contains("corrupted rows cache"),
        "{e}"
    );
    // Cut off.
    bytes[at] ^= 0x10;
    bytes.truncate(bytes.len() - 100);
    std::fs::write(file, &bytes).unwrap();
    let e = run_fails(worker(logic, &d.join("work-cut"), "1/2"));
    assert!(e.contains(s(file)) && e.contains("cut-off"), "{e}");
}

#[cfg(target_os = "linux")]
#[test]
fn a_worker_removes_the_temporaries_a_killed_writer_left_of_its_file() {
    let dir = tempfile::TempDir::new().unwrap();
    let (work, rows) = (dir.path().join("work"), dir.path().join("rows"));
    let worker = |work: &Path| {
        let out = ok(&[
            "solve",
            "--logic",
            "vertical-tiny",
            "--shard",
            "0/2",
            "--layer",
            "0",
            "--work",
            s(work),
            "--rows-cache",
            s(&rows),
            "--threads",
            "2",
        ]);
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    worker(&work);
    let file = cache_files(&rows, 0, 2).remove(0);
    let name = file.file_name().unwrap().to_str().unwrap().to_string();
    std::fs::remove_file(&file).unwrap();
    // What a killed writer leaves: a temporary of a dead process on this host; and a live
    // one's (this test's own process), which stays.
    let mut child = Command::new("true").spawn().unwrap();
    let dead = child.id();
    child.wait().unwrap();
    let host = casx_mdp::sharded::rows_cache_host_tag().expect("a Linux host has a host name");
    let stale = rows.join(format!(".{name}.tmp.{dead}.{host}.Ab12Cd"));
    let live = rows.join(format!(".{name}.tmp.{}.{host}.Ef34Gh", std::process::id()));
    std::fs::write(&stale, vec![0u8; 4096]).unwrap();
    std::fs::write(&live, b"live").unwrap();
    let text = worker(&dir.path().join("work-again"));
    assert!(text.contains("rows cache written to"), "{text}");
    assert!(
        text.contains("removed 1 temporary file(s) of killed writers"),
        "{text}"
    );
    assert!(!stale.exists() && live.exists() && file.is_file());
}

#[test]
fn a_worker_rerun_on_a_corrupted_step_file_fails_naming_it() {
    let dir = tempfile::TempDir::new().unwrap();
    let logic = "horizontal-tiny";
    sharded(logic, 2, dir.path());
    let work = dir.path().join(format!("{logic}-work-2"));
    let worker = |step: usize, shard: &str| {
        casx(&[
            "solve",
            "--logic",
            logic,
            "--shard",
            shard,
            "--layer",
            &step.to_string(),
            "--work",
            s(&work),
            "--threads",
            "1",
        ])
    };
    // Untouched, a rerun verifies.
    let out = worker(12, "1/2");
    assert!(out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("the same bytes as its marker and its files")
    );
    // horizontal-tiny: 10 warm-up iterations, so step 12 is tau layer 2 (with Q rows) and
    // step 7 a warm-up (values only). The last byte of a file is shard 1's, the first shard 0's.
    for (step, file, shard, at_end) in [
        (12, "q.f32", "1/2", true),
        (7, "values.f64", "0/2", false),
        (12, "values.f64", "1/2", true),
    ] {
        let path = work.join(format!("step-{step:04}/{file}"));
        let mut bytes = std::fs::read(&path).unwrap();
        let k = if at_end { bytes.len() - 1 } else { 0 };
        bytes[k] ^= 0x01;
        std::fs::write(&path, &bytes).unwrap();
        let out = worker(step, shard);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{file}: {err}");
        assert!(
            err.contains(&format!("step-{step:04}/{file}"))
                && err.contains("the file is corrupted"),
            "{file}: {err}"
        );
        // The other shard's range is intact: its rerun still verifies.
        let other = if shard == "1/2" { "0/2" } else { "1/2" };
        assert!(worker(step, other).status.success(), "{file}");
        bytes[k] ^= 0x01;
        std::fs::write(&path, &bytes).unwrap();
        assert!(worker(step, shard).status.success(), "{file} repaired");
    }
}
