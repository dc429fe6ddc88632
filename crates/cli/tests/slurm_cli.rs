//! The Slurm backends on a real Slurm cluster (`scripts/slurm-local.sh` starts a single-node
//! one): `casx solve --backend slurm` (one job array per step with `afterok` dependencies, the
//! assembly as the last job, the table equal byte for byte to the in-memory solve), `casx study
//! --backend slurm` (a failed task reported and its dependents cancelled, then the resubmission
//! finishing the study with the local run's files), and `casx simulate --shard` as a job array
//! whose merge is the unsharded simulation.
//!
//! Where Slurm is not running the test fails with the reason when `CASX_REQUIRE_SLURM=1` (CI)
//! and is skipped with the reason printed otherwise.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CASX: &str = env!("CARGO_BIN_EXE_casx");

/// `None` when a Slurm cluster answers, or why not.
fn slurm_missing() -> Option<String> {
    let out = match Command::new("sinfo").args(["-h", "-o", "%T"]).output() {
        Ok(out) => out,
        Err(e) => {
            return Some(format!(
                "`sinfo` cannot run ({e}): Slurm is not installed (run scripts/slurm-local.sh)"
            ));
        }
    };
    let states = String::from_utf8_lossy(&out.stdout);
    if !out.status.success() {
        return Some(format!(
            "`sinfo` failed: {} (start the cluster with scripts/slurm-local.sh)",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    if !states
        .lines()
        .any(|s| matches!(s.trim(), "idle" | "mixed" | "allocated"))
    {
        return Some(format!(
            "no Slurm node is up (sinfo node states: {:?}; scripts/slurm-local.sh starts one)",
            states.trim()
        ));
    }
    None
}

fn require_slurm() -> bool {
    match slurm_missing() {
        None => true,
        Some(reason) => {
            assert!(
                std::env::var("CASX_REQUIRE_SLURM").as_deref() != Ok("1"),
                "CASX_REQUIRE_SLURM=1 but {reason}"
            );
            eprintln!("skipping the Slurm test: {reason}");
            false
        }
    }
}

fn run_with_deadline(args: &[&str], deadline: Duration) -> std::process::Output {
    let mut child = Command::new(CASX)
        .current_dir(casx_testutil::repo_root())
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run casx");
    let started = Instant::now();
    while child.try_wait().expect("wait for casx").is_none() {
        if started.elapsed() > deadline {
            child.kill().ok();
            let out = child.wait_with_output().expect("casx output");
            panic!(
                "casx {args:?} did not finish within {deadline:?} (Slurm jobs pending?):\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    child.wait_with_output().expect("casx output")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn slurm_backend_solves_a_tiny_logic_bitwise_as_the_local_solve() {
    if !require_slurm() {
        return;
    }
    // Slurm's jobs read the work directory from another process tree: a real directory, not a
    // private tmpfs, and the test's own binary.
    let dir = tempfile::TempDir::new().unwrap();
    // The horizontal-tiny preset with fewer steps (the scheduler's latency per dependent job is
    // seconds): 2 warm-up iterations and 4 tau layers, 6 job arrays.
    let preset = include_str!("../../logics/src/presets/horizontal-tiny.toml");
    let text = preset
        .replace("tau_layers = 21", "tau_layers = 4")
        .replace("warm_start_iterations = 10", "warm_start_iterations = 2")
        .replace(
            "name = \"horizontal-tiny\"",
            "name = \"horizontal-tiny-slurm\"",
        );
    assert_ne!(text, preset);
    let logic = dir.path().join("logic.toml");
    std::fs::write(&logic, text).unwrap();
    let sbatch = dir.path().join("sbatch.toml");
    std::fs::write(&sbatch, "time = \"00:10:00\"\ncpus_per_task = 1\n").unwrap();

    let local = dir.path().join("local.casxq");
    let out = run_with_deadline(
        &["solve", "--logic", s(&logic), "--out", s(&local)],
        Duration::from_secs(120),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let work = dir.path().join("work");
    let table = dir.path().join("slurm.casxq");
    let out = run_with_deadline(
        &[
            "solve",
            "--logic",
            s(&logic),
            "--backend",
            "slurm",
            "--work",
            s(&work),
            "--shards",
            "3",
            "--sbatch-config",
            s(&sbatch),
            "--out",
            s(&table),
            "--wait",
        ],
        Duration::from_secs(600),
    );
    assert!(
        out.status.success(),
        "casx solve --backend slurm failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    // The scripts are in the work directory for a person to read and resubmit.
    let step0 = std::fs::read_to_string(work.join("slurm/step-0000.sbatch")).unwrap();
    assert!(step0.contains("#SBATCH --array=0-2"), "{step0}");
    assert!(step0.contains("#SBATCH --time=00:10:00"), "{step0}");
    assert!(
        step0.contains("--shard \"${SLURM_ARRAY_TASK_ID}/3\" --layer 0"),
        "{step0}"
    );
    assert!(work.join("slurm/assemble.sbatch").is_file());
    let submit = std::fs::read_to_string(work.join("slurm/submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterok"), "{submit}");
    // Every task of every step ran as a Slurm job and logged its shard.
    for step in 0..6 {
        for task in 0..3 {
            let log = work.join(format!("slurm/logs/step-{step:04}-{task}.log"));
            let text =
                std::fs::read_to_string(&log).unwrap_or_else(|e| panic!("{}: {e}", log.display()));
            assert!(
                text.contains(&format!("step {step} shard {task}/3")),
                "{}: {text}",
                log.display()
            );
        }
    }
    assert!(
        std::fs::read(&table).unwrap() == std::fs::read(&local).unwrap(),
        "the Slurm table differs from the local solve"
    );

    // With a rows cache: the job scripts pass it on; on this one node every task after step 0
    // finds its shard's file; the table is the same.
    let cached_work = dir.path().join("cached-work");
    let rows = dir.path().join("rows");
    let cached_table = dir.path().join("cached.casxq");
    let out = run_with_deadline(
        &[
            "solve",
            "--logic",
            s(&logic),
            "--backend",
            "slurm",
            "--work",
            s(&cached_work),
            "--shards",
            "3",
            "--rows-cache",
            s(&rows),
            "--sbatch-config",
            s(&sbatch),
            "--out",
            s(&cached_table),
            "--wait",
        ],
        Duration::from_secs(600),
    );
    assert!(
        out.status.success(),
        "casx solve --backend slurm --rows-cache failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let step1 = std::fs::read_to_string(cached_work.join("slurm/step-0001.sbatch")).unwrap();
    assert!(
        step1.contains(&format!("--rows-cache '{}'", s(&rows))),
        "{step1}"
    );
    for task in 0..3 {
        let log = cached_work.join(format!("slurm/logs/step-0001-{task}.log"));
        let text = std::fs::read_to_string(&log).unwrap();
        assert!(
            text.contains("rows read from the rows cache"),
            "{}: {text}",
            log.display()
        );
    }
    assert!(
        std::fs::read(&cached_table).unwrap() == std::fs::read(&local).unwrap(),
        "the Slurm table with a rows cache differs from the local solve"
    );

    // A failing task stops the chain (the later jobs are cancelled, `--kill-on-invalid-dep`)
    // and the submitter reports the task's error: here a foreign file where step 0's markers go.
    let bad_work = dir.path().join("bad-work");
    std::fs::create_dir_all(bad_work.join("step-0000")).unwrap();
    std::fs::write(
        bad_work.join("step-0000/shard-0000-of-0003.done"),
        "garbage\n",
    )
    .unwrap();
    let bad_table = dir.path().join("bad.casxq");
    let out = run_with_deadline(
        &[
            "solve",
            "--logic",
            s(&logic),
            "--backend",
            "slurm",
            "--work",
            s(&bad_work),
            "--shards",
            "3",
            "--sbatch-config",
            s(&sbatch),
            "--out",
            s(&bad_table),
            "--wait",
        ],
        Duration::from_secs(300),
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "a failed chain must fail: {err}");
    assert!(
        err.contains("shard-0000-of-0003.done") && err.contains("not a shard marker"),
        "{err}"
    );
    assert!(!bad_table.exists());
}

/// Every file under `dir` (relative paths, sorted), leaving out the directories `skip`.
fn files_under(dir: &Path, skip: &[&str]) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            let rel = path
                .strip_prefix(dir)
                .unwrap()
                .to_string_lossy()
                .into_owned();
            if skip.contains(&rel.as_str()) {
                continue;
            }
            if path.is_dir() {
                stack.push(path);
            } else {
                out.push(rel);
            }
        }
    }
    out.sort();
    out
}

/// `report.html` without its wall time (`..., 12 s wall time.`), the one number a run's timing
/// changes.
fn without_wall_time(report: &str) -> String {
    let (before, after) = report
        .split_once(" s wall time")
        .expect("the report states its wall time");
    format!(
        "{}<wall time>{after}",
        before.trim_end_matches(|c: char| c.is_ascii_digit())
    )
}

/// Blocks until Slurm lists none of the jobs in `jobs.txt` as pending or running (a test must
/// not remove a directory its jobs still write into).
fn wait_for_jobs_to_end(jobs_txt: &Path) {
    let ids: Vec<String> = std::fs::read_to_string(jobs_txt)
        .unwrap()
        .lines()
        .filter_map(|l| l.split_whitespace().next().map(String::from))
        .collect();
    let started = Instant::now();
    loop {
        let out = Command::new("squeue")
            .args(["-h", "-r", "-t", "PD,R,CG,CF", "-o", "%F"])
            .output()
            .unwrap();
        let queued = String::from_utf8_lossy(&out.stdout);
        if !queued.lines().any(|l| ids.iter().any(|id| id == l.trim())) {
            return;
        }
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "jobs {ids:?} still queued after 300 s"
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}

#[test]
fn slurm_study_reports_a_failed_task_then_resumes_to_the_local_runs_files() {
    if !require_slurm() {
        return;
    }
    let Some(model_dir) = casx_testutil::encounter_model_dir() else {
        return;
    };
    let dir = tempfile::TempDir::new().unwrap();
    let sbatch = dir.path().join("sbatch.toml");
    std::fs::write(&sbatch, "time = \"00:10:00\"\ncpus_per_task = 1\n").unwrap();
    let study = |out: &Path, extra: &[&str]| -> Vec<String> {
        let mut args: Vec<String> = [
            "study",
            "--tiny",
            "--seed",
            "1",
            "--model-dir",
            s(&model_dir),
            "--out",
            s(out),
        ]
        .iter()
        .map(|a| a.to_string())
        .collect();
        args.extend(extra.iter().map(|a| a.to_string()));
        args
    };
    let run = |args: &[String], deadline: Duration| {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        run_with_deadline(&args, deadline)
    };

    let local = dir.path().join("local");
    let started = Instant::now();
    let out = run(&study(&local, &[]), Duration::from_secs(300));
    assert!(
        out.status.success(),
        "the local study failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("local tiny study: {:.1} s", started.elapsed().as_secs_f64());

    let slurm_out = dir.path().join("slurm");
    let slurm_args = study(
        &slurm_out,
        &[
            "--backend",
            "slurm",
            "--shards",
            "2",
            "--sbatch-config",
            s(&sbatch),
            "--wait",
        ],
    );
    // A directory where the second shard of one run is to be written: that task fails after
    // flying, the run's merge and the assembly are cancelled, every other step finishes.
    let obstruction = slurm_out.join("runs/shards/hovering-eu-s/1-of-2.csv");
    std::fs::create_dir_all(&obstruction).unwrap();
    let started = Instant::now();
    let out = run(&slurm_args, Duration::from_secs(600));
    let err = String::from_utf8_lossy(&out.stderr);
    eprintln!(
        "Slurm tiny study with a failing task: {:.1} s",
        started.elapsed().as_secs_f64()
    );
    wait_for_jobs_to_end(&slurm_out.join("slurm/jobs.txt"));
    assert!(
        !out.status.success(),
        "a failed task must fail the study: {err}"
    );
    assert!(
        err.contains("run-hovering-eu-s task 1") && err.contains("1-of-2.csv"),
        "the failed task and its error are not named: {err}"
    );
    assert!(
        err.contains("cancelled because a job they need failed")
            && err.contains("merge-hovering-eu-s")
            && err.contains("assemble"),
        "the cancelled dependents are not named: {err}"
    );
    assert!(!slurm_out.join("results.csv").exists());
    // The scripts are in the directory for a person to read and resubmit.
    let scripts = slurm_out.join("slurm");
    let run_script = std::fs::read_to_string(scripts.join("run-llcem-eu-svh.sbatch")).unwrap();
    for line in [
        "#SBATCH --array=0-1",
        "#SBATCH --time=00:10:00",
        "--task 'run:llcem-eu-svh' --shard \"${SLURM_ARRAY_TASK_ID}/2\"",
    ] {
        assert!(run_script.contains(line), "{line} missing:\n{run_script}");
    }
    for script in [
        "table-speed-tiny",
        "set-llcem",
        "merge-llcem-eu-svh",
        "assemble",
    ] {
        assert!(
            scripts.join(format!("{script}.sbatch")).is_file(),
            "{script}"
        );
    }
    let submit = std::fs::read_to_string(scripts.join("submit.sh")).unwrap();
    assert!(submit.contains("--dependency=afterok:"), "{submit}");

    // Submitted again (without --wait), only what is missing is submitted.
    std::fs::remove_dir(&obstruction).unwrap();
    let started = Instant::now();
    let no_wait: Vec<String> = slurm_args
        .iter()
        .filter(|a| *a != "--wait")
        .cloned()
        .collect();
    let out = run(&no_wait, Duration::from_secs(120));
    assert!(
        out.status.success(),
        "the resubmission failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let listing = std::fs::read_to_string(scripts.join("jobs.txt")).unwrap();
    let jobs: Vec<String> = listing
        .lines()
        .map(|l| l.split_whitespace().nth(1).unwrap().to_string())
        .collect();
    assert_eq!(
        jobs,
        ["run-hovering-eu-s", "merge-hovering-eu-s", "assemble"]
    );
    // `--wait` then follows that submission instead of submitting: the assembly is held until
    // the follower says it follows, so the submission is still running when it looks.
    let assemble_id = listing
        .lines()
        .last()
        .and_then(|l| l.split_whitespace().next())
        .unwrap()
        .to_string();
    let scontrol = |verb: &str| {
        let status = Command::new("scontrol")
            .args([verb, assemble_id.as_str()])
            .status()
            .unwrap();
        assert!(status.success(), "scontrol {verb} {assemble_id}");
    };
    scontrol("hold");
    let mut follower = Command::new(CASX)
        .current_dir(casx_testutil::repo_root())
        .args(&slurm_args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let (lines_tx, lines_rx) = std::sync::mpsc::channel::<String>();
    let stderr = follower.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        use std::io::BufRead;
        for line in std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
        {
            let _ = lines_tx.send(line);
        }
    });
    let mut follower_log = Vec::new();
    loop {
        let line = lines_rx
            .recv_timeout(Duration::from_secs(120))
            .unwrap_or_else(|e| panic!("the follower said nothing ({e}): {follower_log:?}"));
        let follows = line.contains("following the earlier submission's 3 jobs");
        follower_log.push(line);
        if follows {
            break;
        }
    }
    scontrol("release");
    let finished = Instant::now();
    while follower.try_wait().unwrap().is_none() {
        assert!(
            finished.elapsed() < Duration::from_secs(600),
            "the follower did not finish: {follower_log:?}"
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    reader.join().unwrap();
    follower_log.extend(lines_rx.try_iter());
    let status = follower.wait().unwrap();
    eprintln!(
        "Slurm tiny study resubmitted and followed: {:.1} s",
        started.elapsed().as_secs_f64()
    );
    wait_for_jobs_to_end(&slurm_out.join("slurm/jobs.txt"));
    assert!(
        status.success(),
        "the followed study failed: {follower_log:?}"
    );
    assert!(
        follower_log
            .iter()
            .any(|l| l.contains("slurm: 4 of 4 tasks done")),
        "{follower_log:?}"
    );
    assert_eq!(
        std::fs::read_to_string(scripts.join("jobs.txt")).unwrap(),
        listing,
        "the follower submitted jobs"
    );

    let files = files_under(&local, &[]);
    assert_eq!(files, files_under(&slurm_out, &["slurm", "runs/shards"]));
    assert!(files.len() > 50, "{files:?}");
    for file in &files {
        let (a, b) = (
            std::fs::read(local.join(file)).unwrap(),
            std::fs::read(slurm_out.join(file)).unwrap(),
        );
        match file.as_str() {
            // The wall time is the one difference.
            "summary.json" => {
                let parse = |bytes: &[u8]| {
                    let mut v: serde_json::Value = serde_json::from_slice(bytes).unwrap();
                    v.as_object_mut().unwrap().remove("wall_s").unwrap();
                    v
                };
                assert_eq!(parse(&a), parse(&b), "summary.json differs");
            }
            "report.html" => assert!(
                without_wall_time(&String::from_utf8(a).unwrap())
                    == without_wall_time(&String::from_utf8(b).unwrap()),
                "report.html differs beyond its wall time"
            ),
            _ => assert!(a == b, "{file} differs from the local run's"),
        }
    }
}

#[test]
fn slurm_array_of_simulate_shards_merges_into_the_unsharded_simulation() {
    if !require_slurm() {
        return;
    }
    let dir = tempfile::TempDir::new().unwrap();
    let tables = dir.path().join("tables");
    std::fs::create_dir(&tables).unwrap();
    for preset in ["horizontal-tiny", "vertical-tiny"] {
        let table = tables.join(format!("{preset}.casxq"));
        let out = run_with_deadline(
            &["solve", "--logic", preset, "--out", s(&table)],
            Duration::from_secs(120),
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let set = dir.path().join("hovering.casxe");
    let out = run_with_deadline(
        &[
            "encounters",
            "generate",
            "--model",
            "hovering",
            "--n",
            "120",
            "--seed",
            "3",
            "--out",
            s(&set),
        ],
        Duration::from_secs(120),
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let flight = |shard: &str, out: &str| {
        format!(
            "{CASX} simulate --encounters {} --own V+H --intruder V+H --tables {} --seed 3 --threads 1{shard} --out {out}",
            s(&set),
            s(&tables)
        )
    };
    let local = dir.path().join("local.csv");
    let out = Command::new("sh")
        .args(["-c", &flight("", s(&local))])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );

    let shards = dir.path().join("shards");
    std::fs::create_dir(&shards).unwrap();
    let command = flight(
        " --shard ${SLURM_ARRAY_TASK_ID}/3",
        &format!("{}/shard-${{SLURM_ARRAY_TASK_ID}}.csv", s(&shards)),
    );
    let started = Instant::now();
    let out = Command::new("sbatch")
        .args([
            "--wait",
            "--parsable",
            "--array=0-2",
            "--mem=1G",
            "--time=00:10:00",
            &format!("--output={}/shard-%a.log", s(&shards)),
            "--wrap",
            &command,
        ])
        .output()
        .unwrap();
    eprintln!(
        "3 simulate shards through sbatch: {:.1} s",
        started.elapsed().as_secs_f64()
    );
    assert!(
        out.status.success(),
        "the array failed: {}{}",
        String::from_utf8_lossy(&out.stderr),
        std::fs::read_to_string(shards.join("shard-0.log")).unwrap_or_default()
    );
    let merged = dir.path().join("merged.csv");
    let shard_files: Vec<String> = (0..3)
        .map(|i| s(&shards.join(format!("shard-{i}.csv"))).to_string())
        .collect();
    let mut args = vec!["merge", "--out", s(&merged)];
    args.extend(shard_files.iter().map(String::as_str));
    let out = run_with_deadline(&args, Duration::from_secs(60));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for i in 0..3 {
        let log = std::fs::read_to_string(shards.join(format!("shard-{i}.log"))).unwrap();
        assert!(log.contains("encounters       40"), "shard {i}: {log}");
    }
    assert!(
        std::fs::read(&merged).unwrap() == std::fs::read(&local).unwrap(),
        "the merged Slurm shards differ from the unsharded simulation"
    );
}
