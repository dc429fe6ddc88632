//! `casx study --backend slurm`: the study's steps as Slurm jobs.
//!
//! The submitter resolves the plan, writes `study.json` and submits, for each step whose file is
//! not there yet: one job per table (`table-<preset>`), one per set (`set-<name>`), a job array
//! per run (`run-<stem>`, one task per shard of the set; with more than one shard a
//! `merge-<stem>` job joins them), and `assemble`, which writes the results, figures and report
//! through the local run's own path from the finished files, so they are the local run's bytes.
//! Each job waits for the jobs that make its inputs (`afterok`, and `--kill-on-invalid-dep` so
//! that a failed job cancels the jobs after it). Every job runs `casx study` with the study's
//! options and `--task STEP`: a job checks `study.json` like a local run, so no job of another
//! plan writes into the directory. The scripts, `submit.sh` (to resubmit by hand) and the
//! submitted ids (`jobs.txt`) are in `OUT/slurm`, the jobs' logs in `OUT/slurm/logs`.
//! `jobs.txt` has a line per job: `ID NAME TASKS SUBMITTED_AT OUTPUT` (the submission's start in
//! seconds since the Unix epoch, and the file the job makes), which is all `--wait` needs to
//! follow a submission made by another `casx` process ([`attach`]).

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use anyhow::{Context, bail};

use crate::slurm::{self as sbatch, JobScript, QueuedTask, SbatchOptions, shell_quote};
use casx_study::{
    Prepared, StudyObserver, StudyOptions, StudyPlan, operating, plan_runs, prepare, table_file,
};

/// Memory of a job that is not a table's solve when `--mem` is not given: the sets, the
/// simulations and the assembly read the tables through memory maps (page cache, which the
/// kernel reclaims before it fails a job) and hold at most every run's records (about 50 MB in
/// the default study).
const JOB_MEMORY: &str = "2G";

/// How often `--wait` asks `squeue` (a job's start and end take the scheduler seconds anyway).
const POLL_INTERVAL: Duration = Duration::from_secs(2);

/// Consecutive `squeue` failures `--wait` rides out (a minute's worth) before it gives up.
const SQUEUE_RETRIES: u32 = 30;

/// A progress line at least this often while nothing changes.
const QUIET_PROGRESS_INTERVAL: Duration = Duration::from_secs(60);

/// How the study goes to Slurm.
#[derive(Debug, Clone)]
pub struct SlurmBackend {
    /// Simulation tasks per run (the shards of its set).
    pub shards: u64,
    /// The sbatch options of every job (`mem` of a table's solve: estimated when not given).
    pub sbatch: SbatchOptions,
    /// The casx binary the jobs run.
    pub casx: PathBuf,
    /// The directory the jobs start in (the submitter's: relative model paths resolve alike).
    pub workdir: PathBuf,
}

/// One submitted job.
#[derive(Debug, Clone)]
pub struct SubmittedJob {
    /// Its name (the script's stem: `table-speed`, `run-llcem-eu-s`, `assemble`).
    pub name: String,
    /// Slurm's job id.
    pub id: String,
    /// Array tasks (`None`: a single job).
    pub array: Option<usize>,
    /// The file it makes; once Slurm has forgotten the job, its presence (written after the
    /// submission) says it succeeded.
    pub output: PathBuf,
}

impl SubmittedJob {
    fn tasks(&self) -> usize {
        self.array.unwrap_or(1)
    }
    fn label(&self, task: Option<usize>) -> String {
        match task {
            Some(t) => format!("{} task {t} (job {}_{t})", self.name, self.id),
            None => format!("{} (job {})", self.name, self.id),
        }
    }
}

/// What was submitted.
#[derive(Debug, Clone)]
pub struct Submission {
    /// The jobs, in submission order (`assemble` last).
    pub jobs: Vec<SubmittedJob>,
    /// `OUT/slurm`.
    pub scripts_dir: PathBuf,
    /// When the submission began.
    pub submitted_at: SystemTime,
}

impl Submission {
    /// The assembly job (always submitted: it rewrites the results from the files).
    pub fn assemble(&self) -> &SubmittedJob {
        self.jobs
            .last()
            .expect("the assembly job is always submitted")
    }
    fn log(&self, job: &SubmittedJob, task: Option<usize>) -> PathBuf {
        let name = match task {
            Some(t) => format!("{}-{t}.log", job.name),
            None => format!("{}.log", job.name),
        };
        self.scripts_dir.join("logs").join(name)
    }
}

/// The `casx study` arguments that give the plan of `options` (the jobs' common arguments).
pub(crate) fn study_arguments(options: &StudyOptions) -> anyhow::Result<Vec<String>> {
    let mut args = vec![
        "study".to_string(),
        "--out".into(),
        options.out.to_string_lossy().into_owned(),
    ];
    if options.quick {
        args.push("--quick".into());
    }
    if options.tiny {
        args.push("--tiny".into());
    }
    for (flag, n) in [
        ("--n-llcem", options.n_llcem),
        ("--n-opsuit", options.n_opsuit),
        ("--n-hovering", options.n_hovering),
    ] {
        if let Some(n) = n {
            args.push(flag.into());
            args.push(n.to_string());
        }
    }
    if let Some(seed) = options.seed {
        args.push("--seed".into());
        args.push(seed.to_string());
    }
    match &options.spec {
        None => {}
        Some(casx_study::SpecChoice::File(path)) => {
            args.push("--spec".into());
            args.push(absolute(path)?.to_string_lossy().into_owned());
        }
        Some(casx_study::SpecChoice::Given(_)) => {
            anyhow::bail!("a spec given in code (with logics from code) runs locally, not on Slurm")
        }
    }
    if let Some(dir) = &options.model_dir {
        args.push("--model-dir".into());
        args.push(absolute(dir)?.to_string_lossy().into_owned());
    }
    args.push("--operating-point".into());
    args.push(match &options.operating_point {
        operating::OperatingPointChoice::Default => "default".into(),
        operating::OperatingPointChoice::Paper => "paper".into(),
        operating::OperatingPointChoice::Files(files) => files
            .iter()
            .map(|f| absolute(f).map(|f| f.to_string_lossy().into_owned()))
            .collect::<anyhow::Result<Vec<_>>>()?
            .join(","),
    });
    if options.logics == casx_study::LogicFamily::Held {
        args.push("--logics".into());
        args.push("held".into());
    }
    if options.pilot_delay != casx_dynamics::DelayModel::CLASSIC {
        args.push("--pilot-delay".into());
        args.push(options.pilot_delay.to_string());
    }
    Ok(args)
}

fn absolute(path: &Path) -> anyhow::Result<PathBuf> {
    Ok(if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()?.join(path)
    })
}

/// The ids in `jobs.txt` of an earlier submission into the directory.
fn earlier_jobs(scripts_dir: &Path) -> HashSet<String> {
    std::fs::read_to_string(scripts_dir.join("jobs.txt"))
        .map(|text| {
            text.lines()
                .filter_map(|l| l.split_whitespace().next().map(String::from))
                .collect()
        })
        .unwrap_or_default()
}

/// The memory of a table's solve: the solver's own estimate with a quarter and 512 MiB more
/// (the estimate extrapolates a few hundred states' rows).
fn table_memory(config: &casx_logics::LogicConfig) -> anyhow::Result<String> {
    let estimate = casx_logics::estimate_memory(config)?;
    let bytes = estimate.total_bytes() + estimate.total_bytes() / 4 + (512 << 20);
    Ok(format!("{}M", bytes.div_ceil(1 << 20)))
}

struct PlannedJob {
    name: String,
    array: Option<usize>,
    task: String,
    after: Vec<usize>,
    mem: Option<String>,
    output: PathBuf,
}

/// The jobs of the steps whose files are missing, in an order where each job's dependencies
/// come before it.
fn plan_jobs(prepared: &Prepared, shards: u64) -> anyhow::Result<Vec<PlannedJob>> {
    let plan: &StudyPlan = &prepared.plan;
    let layout = &prepared.layout;
    let mut jobs = Vec::new();
    let mut table_job: Vec<Option<usize>> = vec![None; plan.tables.len()];
    for (slot, job) in table_job.iter_mut().enumerate() {
        let (path, config) = table_file(prepared, slot)?;
        if path.exists() {
            continue;
        }
        *job = Some(jobs.len());
        jobs.push(PlannedJob {
            name: format!("table-{}", plan.tables[slot]),
            array: None,
            task: format!("table:{}", plan.tables[slot]),
            after: Vec::new(),
            mem: Some(table_memory(&config)?),
            output: path,
        });
    }
    let mut set_job = Vec::new();
    for name in plan.spec.sets.iter().map(|s| &s.name) {
        let path = layout.set(name);
        if path.exists() {
            set_job.push(None);
            continue;
        }
        set_job.push(Some(jobs.len()));
        jobs.push(PlannedJob {
            name: format!("set-{name}"),
            array: None,
            task: format!("set:{name}"),
            after: Vec::new(),
            mem: None,
            output: path,
        });
    }
    for key in plan_runs(plan) {
        let path = layout.run(&key);
        if path.exists() {
            continue;
        }
        let set = plan
            .spec
            .sets
            .iter()
            .position(|s| s.name == key.set)
            .expect("a run's set is in the plan");
        let slots = key.table_slots(plan)?;
        let after: Vec<usize> = set_job[set]
            .into_iter()
            .chain(
                (0..slots.len())
                    .filter(|&s| slots[s])
                    .filter_map(|s| table_job[s]),
            )
            .collect();
        let stem = key.stem();
        let sharded = shards > 1;
        jobs.push(PlannedJob {
            name: format!("run-{stem}"),
            array: sharded.then_some(shards as usize),
            task: format!("run:{stem}"),
            after,
            mem: None,
            // The merge's file: a sharded run's array is judged by it once Slurm forgets it.
            output: path.clone(),
        });
        if sharded {
            let flown = jobs.len() - 1;
            jobs.push(PlannedJob {
                name: format!("merge-{stem}"),
                array: None,
                task: format!("merge:{stem}"),
                after: vec![flown],
                mem: None,
                output: path,
            });
        }
    }
    // The assembly needs every table (the alerting profile), set and run.
    let after: Vec<usize> = (0..jobs.len()).collect();
    jobs.push(PlannedJob {
        name: "assemble".into(),
        array: None,
        task: "assemble".into(),
        after,
        mem: None,
        output: layout.file("summary.json"),
    });
    Ok(jobs)
}

/// Writes the job scripts and submits the steps not yet done. Refuses while jobs of an earlier
/// submission into the directory are still queued (two jobs would write one file).
pub fn submit(
    options: &StudyOptions,
    backend: &SlurmBackend,
    observer: &dyn StudyObserver,
) -> anyhow::Result<Submission> {
    anyhow::ensure!(backend.shards >= 1, "--shards must be at least 1");
    std::fs::create_dir_all(&options.out)
        .with_context(|| format!("creating {}", options.out.display()))?;
    // The jobs find the directory from wherever they start.
    let options = StudyOptions {
        out: std::fs::canonicalize(&options.out)?,
        ..options.clone()
    };
    let scripts_dir = options.out.join("slurm");
    let logs = scripts_dir.join("logs");
    let earlier = earlier_jobs(&scripts_dir);
    if !earlier.is_empty() {
        let active: Vec<String> = sbatch::queue(&earlier)?
            .into_iter()
            .filter(QueuedTask::is_active)
            .map(|t| t.job)
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect();
        if !active.is_empty() {
            let jobs_txt = scripts_dir.join("jobs.txt");
            bail!(
                "{} jobs of an earlier submission into {} are still queued or running (the first: {}): wait for them, or cancel them with `scancel $(cut -d' ' -f1 {})`, then submit again",
                active.len(),
                options.out.display(),
                active[0],
                jobs_txt.display()
            );
        }
    }
    // Nothing of this study is running: the temporaries of interrupted steps can go.
    let prepared = prepare(&options, true)?;
    std::fs::create_dir_all(&logs).with_context(|| format!("creating {}", logs.display()))?;
    // The scripts of an earlier submission would be mistaken for this one's.
    for entry in std::fs::read_dir(&scripts_dir)? {
        let path = entry?.path();
        if path.extension().is_some_and(|e| e == "sbatch") {
            std::fs::remove_file(&path).with_context(|| format!("removing {}", path.display()))?;
        }
    }

    let planned = plan_jobs(&prepared, backend.shards)?;
    let started_at = SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let common = study_arguments(&options)?
        .iter()
        .map(|a| shell_quote(a))
        .collect::<Vec<_>>()
        .join(" ");
    let casx = shell_quote(&backend.casx.to_string_lossy());
    let workdir = shell_quote(&backend.workdir.to_string_lossy());
    let mut scripts: Vec<(JobScript, Vec<usize>)> = Vec::new();
    for job in &planned {
        let mut command = format!(
            "cd {workdir}\nexec {casx} {common} --task {}",
            shell_quote(&job.task)
        );
        let sharded = job.task.starts_with("run:") && backend.shards > 1;
        if sharded {
            command.push_str(&format!(
                " --shard \"${{SLURM_ARRAY_TASK_ID}}/{}\"",
                backend.shards
            ));
        }
        if job.task.starts_with("merge:") {
            command.push_str(&format!(" --shards {}", backend.shards));
        }
        if job.task == "assemble" {
            command.push_str(&format!(" --started-at {started_at}"));
        }
        command.push_str(" --threads \"${SLURM_CPUS_PER_TASK:-1}\"");
        let sbatch_options = SbatchOptions {
            mem: backend
                .sbatch
                .mem
                .clone()
                .or_else(|| job.mem.clone())
                .or_else(|| Some(JOB_MEMORY.into())),
            ..backend.sbatch.clone()
        };
        let log = match job.array {
            Some(_) => logs.join(format!("{}-%a.log", job.name)),
            None => logs.join(format!("{}.log", job.name)),
        };
        let script = sbatch::write_script(
            &scripts_dir.join(format!("{}.sbatch", job.name)),
            &format!("casx-{}", job.name),
            job.array,
            &log,
            &sbatch_options,
            &command,
        )?;
        scripts.push((script, job.after.clone()));
    }
    let submit_sh = sbatch::write_submit_script(&scripts_dir, &scripts)?;
    observer.step(&format!(
        "{} job scripts in {} (resubmit with {})",
        scripts.len(),
        scripts_dir.display(),
        submit_sh.display()
    ));

    let submitted_at = SystemTime::now();
    let jobs_txt = scripts_dir.join("jobs.txt");
    let mut listing = String::new();
    let mut jobs: Vec<SubmittedJob> = Vec::new();
    for ((script, after), job) in scripts.iter().zip(&planned) {
        let after_ids: Vec<String> = after.iter().map(|&a| jobs[a].id.clone()).collect();
        let id = match sbatch::submit(script, &after_ids, false) {
            Ok(id) => id,
            Err(e) => {
                // Half a submission would leave jobs that wait for ones never submitted.
                let ids: Vec<String> = jobs.iter().map(|j| j.id.clone()).collect();
                let cancelled = sbatch::cancel(&ids);
                return Err(e.context(match cancelled {
                    Ok(()) if ids.is_empty() => "submitting the study".to_string(),
                    Ok(()) => format!(
                        "submitting the study (the {} jobs submitted before were cancelled)",
                        ids.len()
                    ),
                    Err(c) => format!(
                        "submitting the study; cancelling the jobs submitted before failed too ({c:#})"
                    ),
                }));
            }
        };
        listing.push_str(&format!(
            "{id} {} {} {} {}\n",
            job.name,
            job.array.map_or(1, |n| n),
            unix_seconds(submitted_at),
            job.output.display()
        ));
        // Written after every submission, so that a later one sees what is queued.
        std::fs::write(&jobs_txt, &listing)
            .with_context(|| format!("writing {}", jobs_txt.display()))?;
        jobs.push(SubmittedJob {
            name: job.name.clone(),
            id,
            array: job.array,
            output: job.output.clone(),
        });
    }
    Ok(Submission {
        jobs,
        scripts_dir,
        submitted_at,
    })
}

fn unix_seconds(t: SystemTime) -> u64 {
    t.duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

/// The submission into `options.out` whose jobs are still queued or running, read back from its
/// `jobs.txt`, for `--wait` to follow; `None` when there is none (no `jobs.txt`, or every job
/// has ended). The directory must hold this study's plan, as for a submission.
pub fn attach(options: &StudyOptions) -> anyhow::Result<Option<Submission>> {
    let Ok(out) = std::fs::canonicalize(&options.out) else {
        return Ok(None);
    };
    let scripts_dir = out.join("slurm");
    let jobs_txt = scripts_dir.join("jobs.txt");
    let Ok(text) = std::fs::read_to_string(&jobs_txt) else {
        return Ok(None);
    };
    // Whether anything is still running comes first, from the ids alone: a listing that a
    // failed submission left half-written, or that an older casx wrote, is only a problem when
    // its jobs are still there to follow.
    let earlier = earlier_jobs(&scripts_dir);
    if earlier.is_empty() || !sbatch::queue(&earlier)?.iter().any(QueuedTask::is_active) {
        return Ok(None);
    }
    prepare(
        &StudyOptions {
            out: out.clone(),
            ..options.clone()
        },
        false,
    )?;
    let mut jobs = Vec::new();
    let mut submitted_at = None;
    for (n, line) in text.lines().enumerate() {
        let bad = |what: &str| {
            anyhow::anyhow!(
                "{} line {}: {what} (expected `ID NAME TASKS SUBMITTED_AT OUTPUT`; its jobs are still queued or running, but a jobs.txt written by an older casx cannot be followed: use squeue)",
                jobs_txt.display(),
                n + 1
            )
        };
        let mut fields = line.splitn(5, ' ');
        let (Some(id), Some(name), Some(tasks), Some(at), Some(output)) = (
            fields.next(),
            fields.next(),
            fields.next(),
            fields.next(),
            fields.next(),
        ) else {
            return Err(bad("fewer than 5 fields"));
        };
        let tasks: usize = tasks
            .parse()
            .map_err(|_| bad(&format!("TASKS `{tasks}` is not a count")))?;
        let at: u64 = at
            .parse()
            .map_err(|_| bad(&format!("SUBMITTED_AT `{at}` is not a number of seconds")))?;
        submitted_at.get_or_insert(at);
        jobs.push(SubmittedJob {
            name: name.to_string(),
            id: id.to_string(),
            // Only runs with more than one shard are arrays (`plan_jobs`).
            array: (name.starts_with("run-") && tasks > 1).then_some(tasks),
            output: PathBuf::from(output),
        });
    }
    if jobs.is_empty() || jobs.last().is_some_and(|j| j.name != "assemble") {
        bail!(
            "{} does not end with the assembly job, and some of its jobs are still queued or running: a submission may be under way; wait for it, or cancel them with `scancel $(cut -d' ' -f1 {})`",
            jobs_txt.display(),
            jobs_txt.display()
        );
    }
    Ok(Some(Submission {
        jobs,
        scripts_dir,
        submitted_at: std::time::UNIX_EPOCH
            + Duration::from_secs(submitted_at.expect("jobs.txt has a line")),
    }))
}

/// A task's end as `--wait` saw it.
#[derive(Debug, Clone, PartialEq)]
enum Ended {
    Completed,
    /// Failed, timed out, out of memory or cancelled by hand.
    Failed(String),
    /// Cancelled by Slurm because a job it needs failed.
    Cancelled,
}

/// The first `error:` line of a log (what `casx` prints when it fails), else its last line (what
/// the shell or Slurm said: a failed `cd`, `slurmstepd: error: ... oom_kill`).
fn error_line(log: &Path) -> Option<String> {
    let text = std::fs::read_to_string(log).ok()?;
    text.lines()
        .find(|l| l.starts_with("error:"))
        .or_else(|| text.lines().rev().find(|l| !l.trim().is_empty()))
        .map(|l| l.to_string())
}

fn written_since(path: &Path, since: SystemTime) -> bool {
    std::fs::metadata(path)
        .and_then(|m| m.modified())
        .is_ok_and(|t| t >= since)
}

/// Follows the submission until every job has ended, with a progress line on each change (and
/// at least every minute). A failed task is reported as soon as it is seen; at the end an error
/// names each failed task with its log's error line and the jobs cancelled after it.
pub fn wait(submission: &Submission, observer: &dyn StudyObserver) -> anyhow::Result<()> {
    let ids: HashSet<String> = submission.jobs.iter().map(|j| j.id.clone()).collect();
    // (job index, task) -> how it ended, once seen.
    let mut ended: std::collections::BTreeMap<(usize, Option<usize>), Ended> = Default::default();
    let total: usize = submission.jobs.iter().map(SubmittedJob::tasks).sum();
    let mut last_line = String::new();
    let mut last_at = Instant::now();
    let mut squeue_failures = 0u32;
    loop {
        let queued = match sbatch::queue(&ids) {
            Ok(queued) => {
                squeue_failures = 0;
                queued
            }
            // A busy controller times a query out now and then; the jobs go on regardless.
            Err(e) if squeue_failures < SQUEUE_RETRIES => {
                squeue_failures += 1;
                observer.warning(&format!("{e:#}; asking again"));
                std::thread::sleep(POLL_INTERVAL);
                continue;
            }
            Err(e) => return Err(e.context("following the study's Slurm jobs")),
        };
        let mut active = 0usize;
        let mut running = 0usize;
        let mut unjudged: Vec<(usize, Option<usize>)> = Vec::new();
        for (index, job) in submission.jobs.iter().enumerate() {
            let tasks: Vec<&QueuedTask> = queued.iter().filter(|t| t.job == job.id).collect();
            for t in &tasks {
                if t.is_active() {
                    active += 1;
                    if t.state == "RUNNING" {
                        running += 1;
                    }
                    continue;
                }
                let key = (index, job.array.map(|_| t.task.unwrap_or(0)));
                if ended.contains_key(&key) {
                    continue;
                }
                let how = if t.state == "COMPLETED" {
                    Ended::Completed
                } else if t.reason.starts_with("Dependency") {
                    Ended::Cancelled
                } else {
                    Ended::Failed(format!("{} ({})", t.state, t.reason))
                };
                if let Ended::Failed(state) = &how {
                    let log = submission.log(job, key.1);
                    observer.warning(&format!(
                        "{} {state}: {}",
                        job.label(key.1),
                        error_line(&log).unwrap_or_else(|| format!("see {}", log.display()))
                    ));
                }
                ended.insert(key, how);
            }
            // Slurm lists a job for `MinJobAge` after it ended, then forgets it: a forgotten
            // job's tasks ended as its file says. A sharded run's file is written by its merge
            // job, which may still be queued or running (a follower that attached late): so a
            // forgotten job without its file is judged only once nothing is active.
            if tasks.is_empty() {
                for task in job.array.map_or(vec![None], |n| (0..n).map(Some).collect()) {
                    if ended.contains_key(&(index, task)) {
                        continue;
                    }
                    if written_since(&job.output, submission.submitted_at) {
                        ended.insert((index, task), Ended::Completed);
                    } else {
                        unjudged.push((index, task));
                    }
                }
            }
        }
        if active == 0 {
            for key in unjudged.drain(..) {
                ended
                    .entry(key)
                    .or_insert_with(|| Ended::Failed("ended, and Slurm no longer lists it".into()));
            }
        }
        let failed = ended
            .values()
            .filter(|e| matches!(e, Ended::Failed(_)))
            .count();
        let cancelled = ended.values().filter(|e| **e == Ended::Cancelled).count();
        let completed = ended.values().filter(|e| **e == Ended::Completed).count();
        let line = format!(
            "slurm: {completed} of {total} tasks done, {running} running, {} waiting{}{}",
            active - running,
            if failed > 0 {
                format!(", {failed} failed")
            } else {
                String::new()
            },
            if cancelled > 0 {
                format!(", {cancelled} cancelled")
            } else {
                String::new()
            }
        );
        if line != last_line || last_at.elapsed() >= QUIET_PROGRESS_INTERVAL {
            observer.step(&line);
            last_line = line;
            last_at = Instant::now();
        }
        if active == 0 {
            break;
        }
        std::thread::sleep(POLL_INTERVAL);
    }
    let mut failures = Vec::new();
    let mut cancelled = Vec::new();
    for ((index, task), how) in &ended {
        let job = &submission.jobs[*index];
        match how {
            Ended::Completed => {}
            Ended::Cancelled => cancelled.push(job.label(*task)),
            Ended::Failed(state) => {
                let log = submission.log(job, *task);
                failures.push(format!(
                    "{} {state}: {} says `{}`",
                    job.label(*task),
                    log.display(),
                    error_line(&log).unwrap_or_else(|| "nothing".into())
                ));
            }
        }
    }
    if failures.is_empty() && cancelled.is_empty() {
        let assemble = submission.assemble();
        anyhow::ensure!(
            written_since(&assemble.output, submission.submitted_at),
            "every job ended but {} was not written",
            assemble.output.display()
        );
        return Ok(());
    }
    bail!(
        "the study's Slurm jobs did not all succeed:\n  {}{}\nthe finished steps' files are kept: submit again with the same options to run what is missing",
        failures.join("\n  "),
        if cancelled.is_empty() {
            String::new()
        } else {
            format!(
                "\n  cancelled because a job they need failed: {}",
                cancelled.join(", ")
            )
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use casx_study::{OperatingPointChoice, StudyOptions, prepare, table_file};

    fn names(jobs: &[PlannedJob], indices: &[usize]) -> Vec<String> {
        indices.iter().map(|&i| jobs[i].name.clone()).collect()
    }

    #[test]
    fn a_logs_error_line_is_casxs_or_else_its_last_line() {
        let dir = tempfile::tempdir().unwrap();
        let log = dir.path().join("run.log");
        std::fs::write(
            &log,
            "[   0.0s] simulating\nerror: writing x: Is a directory\ndone\n",
        )
        .unwrap();
        assert_eq!(
            error_line(&log).as_deref(),
            Some("error: writing x: Is a directory")
        );
        std::fs::write(
            &log,
            "progress: 3/10\nslurmstepd: error: Detected 1 oom_kill event\n\n",
        )
        .unwrap();
        assert_eq!(
            error_line(&log).as_deref(),
            Some("slurmstepd: error: Detected 1 oom_kill event")
        );
        assert_eq!(error_line(&dir.path().join("absent.log")), None);
    }

    #[test]
    fn the_graph_has_a_job_per_missing_step_and_each_waits_for_its_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let options = StudyOptions {
            out: dir.path().join("study"),
            quick: false,
            tiny: true,
            n_llcem: None,
            n_opsuit: None,
            n_hovering: None,
            seed: Some(1),
            threads: None,
            model_dir: None,
            operating_point: OperatingPointChoice::Default,
            pilot_delay: casx_dynamics::DelayModel::CLASSIC,
            logics: casx_study::LogicFamily::Paper,
            spec: None,
        };
        let prepared = prepare(&options, true).unwrap();
        let jobs = plan_jobs(&prepared, 2).unwrap();
        // 3 tables, 3 sets, 45 runs of two shards each with their merges, the assembly.
        assert_eq!(jobs.len(), 3 + 3 + 45 * 2 + 1);
        let find = |jobs: &[PlannedJob], name: &str| {
            jobs.iter()
                .find(|j| j.name == name)
                .unwrap_or_else(|| panic!("no job {name}"))
                .after
                .clone()
        };
        assert_eq!(
            names(&jobs, &find(&jobs, "run-llcem-ee-vh")),
            ["set-llcem", "table-horizontal-tiny", "table-vertical-tiny"]
        );
        assert_eq!(
            names(&jobs, &find(&jobs, "run-opsuit-eu-none")),
            ["set-opsuit"]
        );
        assert_eq!(
            names(&jobs, &find(&jobs, "merge-llcem-ee-vh")),
            ["run-llcem-ee-vh"]
        );
        let run = jobs.iter().find(|j| j.name == "run-llcem-ee-vh").unwrap();
        assert_eq!((run.array, run.task.as_str()), (Some(2), "run:llcem-ee-vh"));
        let assemble = jobs.last().unwrap();
        assert_eq!(assemble.name, "assemble");
        assert_eq!(assemble.after.len(), jobs.len() - 1);

        // A step whose file exists is not submitted, and nothing waits for it; unsharded runs
        // have no merge.
        let (vertical, _) = table_file(&prepared, 2).unwrap();
        std::fs::write(&vertical, b"solved elsewhere").unwrap();
        std::fs::write(prepared.layout.set("llcem"), b"generated elsewhere").unwrap();
        std::fs::write(
            prepared.layout.run(&casx_study::RunKey {
                set: "opsuit".into(),
                equipage: "eu".into(),
                logics: "none".into(),
            }),
            b"flown elsewhere",
        )
        .unwrap();
        let jobs = plan_jobs(&prepared, 1).unwrap();
        assert_eq!(jobs.len(), 2 + 2 + 44 + 1);
        assert_eq!(
            names(&jobs, &find(&jobs, "run-llcem-ee-vh")),
            ["table-horizontal-tiny"]
        );
        assert!(jobs.iter().all(|j| j.name != "run-opsuit-eu-none"));
        assert!(jobs.iter().all(|j| !j.name.starts_with("merge-")));
        assert_eq!(
            jobs.iter()
                .find(|j| j.name == "run-llcem-ee-vh")
                .unwrap()
                .array,
            None
        );
    }
}
