//! The Slurm backend: one job script per job in a directory for a person to read and resubmit
//! (`submit.sh`), submitted with `sbatch` and `afterok` dependencies (`--kill-on-invalid-dep`,
//! so that a failed job cancels the jobs after it), the ids listed in `jobs.txt`, and followed
//! with `squeue` ([`wait`]).
//!
//! `jobs.txt` has a line per job: `ID NAME TASKS SUBMITTED_AT OUTPUT` (the submission's start
//! in seconds since the Unix epoch, and the file the job makes, `-` when none is known), which
//! is all [`wait`] needs to follow a submission made by another process ([`attach`]).

use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

use casx_study::StudyObserver;

use crate::error::{ClusterError, Result, io};
use crate::sbatch::{self, JobScript, QueuedTask, SbatchOptions, shell_quote};
use crate::{Backend, Executed, Invocation, JobGraph, Piece, WorkerCommand};

/// How often [`wait`] asks `squeue` (a job's start and end take the scheduler seconds anyway).
const POLL_INTERVAL: Duration = Duration::from_secs(2);

/// Consecutive `squeue` failures [`wait`] rides out (a minute's worth) before it gives up.
const SQUEUE_RETRIES: u32 = 30;

/// A progress line at least this often while nothing changes.
const QUIET_PROGRESS_INTERVAL: Duration = Duration::from_secs(60);

/// The Slurm backend.
#[derive(Debug, Clone)]
pub struct Slurm<W> {
    /// How each job's worker is started.
    pub worker: W,
    /// The sbatch options of every job (`mem`, when set, wins over each job's own).
    pub sbatch: SbatchOptions,
    /// The memory of a job that gives none.
    pub default_mem: Option<String>,
    /// Where the scripts, `submit.sh`, `jobs.txt` and `logs/` go.
    pub scripts_dir: PathBuf,
    /// Follow the jobs until they have all ended ([`wait`]).
    pub wait: bool,
}

/// One submitted job.
#[derive(Debug, Clone, PartialEq)]
pub struct SubmittedJob {
    /// Its name (the script's stem: `table-speed`, `run-llcem-eu-s`, `assemble`).
    pub name: String,
    /// Slurm's job id.
    pub id: String,
    /// Array tasks (`None`: a single job).
    pub array: Option<usize>,
    /// The file it makes, when known.
    pub output: Option<PathBuf>,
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
    /// What the graph does (in messages).
    pub title: String,
    /// The jobs, in submission order.
    pub jobs: Vec<SubmittedJob>,
    /// The scripts' directory.
    pub scripts_dir: PathBuf,
    /// When the submission began.
    pub submitted_at: SystemTime,
}

impl Submission {
    /// The last job (the one that makes the graph's result).
    pub fn last(&self) -> &SubmittedJob {
        self.jobs.last().expect("a submission has jobs")
    }
    /// Every task of every job.
    pub fn task_count(&self) -> usize {
        self.jobs.iter().map(SubmittedJob::tasks).sum()
    }
    /// `jobs.txt`.
    pub fn jobs_txt(&self) -> PathBuf {
        self.scripts_dir.join("jobs.txt")
    }
    /// The logs' directory.
    pub fn logs(&self) -> PathBuf {
        self.scripts_dir.join("logs")
    }
    fn log(&self, job: &SubmittedJob, task: Option<usize>) -> PathBuf {
        let name = match task {
            Some(t) => format!("{}-{t}.log", job.name),
            None => format!("{}.log", job.name),
        };
        self.logs().join(name)
    }
}

/// A worker's command line as shell text: literal words quoted unless they are plain
/// (letters, digits, `-`), words with a Slurm variable in double quotes.
pub fn shell_command(invocation: &Invocation) -> String {
    let mut text = String::new();
    if let Some(dir) = &invocation.workdir {
        text.push_str(&format!("cd {}\n", shell_quote(&dir.to_string_lossy())));
    }
    text.push_str("exec ");
    text.push_str(&shell_quote(&invocation.program.to_string_lossy()));
    for word in &invocation.args {
        text.push(' ');
        match word.0.as_slice() {
            [Piece::Text(t)]
                if !t.is_empty() && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '-') =>
            {
                text.push_str(t)
            }
            [Piece::Text(t)] => text.push_str(&shell_quote(t)),
            pieces => {
                text.push('"');
                for piece in pieces {
                    match piece {
                        Piece::Text(t) => {
                            for c in t.chars() {
                                if matches!(c, '"' | '\\' | '$' | '`') {
                                    text.push('\\');
                                }
                                text.push(c);
                            }
                        }
                        Piece::ArrayIndex => text.push_str("${SLURM_ARRAY_TASK_ID}"),
                        Piece::Threads => text.push_str("${SLURM_CPUS_PER_TASK:-1}"),
                    }
                }
                text.push('"');
            }
        }
    }
    text
}

/// The ids in `jobs.txt` of an earlier submission into `scripts_dir`.
fn earlier_jobs(scripts_dir: &Path) -> HashSet<String> {
    std::fs::read_to_string(scripts_dir.join("jobs.txt"))
        .map(|text| {
            text.lines()
                .filter_map(|l| l.split_whitespace().next().map(String::from))
                .collect()
        })
        .unwrap_or_default()
}

/// Refuses while jobs of an earlier submission into `scripts_dir` are still queued or running
/// (two jobs would write one file).
pub fn refuse_if_active(scripts_dir: &Path) -> Result<()> {
    let earlier = earlier_jobs(scripts_dir);
    if earlier.is_empty() {
        return Ok(());
    }
    let active: Vec<String> = sbatch::queue(&earlier)?
        .into_iter()
        .filter(QueuedTask::is_active)
        .map(|t| t.job)
        .collect::<BTreeSet<_>>()
        .into_iter()
        .collect();
    if let Some(first) = active.first() {
        return Err(ClusterError::StillQueued {
            count: active.len(),
            dir: scripts_dir.parent().unwrap_or(scripts_dir).to_path_buf(),
            first: first.clone(),
            jobs_txt: scripts_dir.join("jobs.txt"),
        });
    }
    Ok(())
}

fn unix_seconds(t: SystemTime) -> u64 {
    t.duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

impl<T, W: WorkerCommand<T>> Backend<T> for Slurm<W> {
    fn execute(&self, graph: &JobGraph<T>, observer: &dyn StudyObserver) -> Result<Executed> {
        let submission = self.submit(graph, observer)?;
        if self.wait {
            wait(&submission, observer)?;
        }
        Ok(Executed::Submitted(submission))
    }
}

impl<W> Slurm<W> {
    /// Writes the scripts and submits every job of `graph`.
    pub fn submit<T>(&self, graph: &JobGraph<T>, observer: &dyn StudyObserver) -> Result<Submission>
    where
        W: WorkerCommand<T>,
    {
        refuse_if_active(&self.scripts_dir)?;
        let logs = self.scripts_dir.join("logs");
        std::fs::create_dir_all(&logs).map_err(io("creating", &logs))?;
        // The scripts of an earlier submission would be mistaken for this one's.
        for entry in
            std::fs::read_dir(&self.scripts_dir).map_err(io("reading", &self.scripts_dir))?
        {
            let path = entry.map_err(io("reading", &self.scripts_dir))?.path();
            if path.extension().is_some_and(|e| e == "sbatch") {
                std::fs::remove_file(&path).map_err(io("removing", &path))?;
            }
        }
        let mut scripts: Vec<(JobScript, Vec<usize>)> = Vec::with_capacity(graph.jobs.len());
        for job in &graph.jobs {
            let command = shell_command(&self.worker.invocation(job)?);
            let options = SbatchOptions {
                mem: self
                    .sbatch
                    .mem
                    .clone()
                    .or_else(|| job.mem.clone())
                    .or_else(|| self.default_mem.clone()),
                cpus_per_task: if job.single_threaded {
                    Some(1)
                } else {
                    self.sbatch.cpus_per_task
                },
                ..self.sbatch.clone()
            };
            let log = match job.array {
                Some(_) => logs.join(format!("{}-%a.log", job.name)),
                None => logs.join(format!("{}.log", job.name)),
            };
            let script = sbatch::write_script(
                &self.scripts_dir.join(format!("{}.sbatch", job.name)),
                &format!("{}-{}", graph.prefix, job.name),
                job.array,
                &log,
                &options,
                &command,
            )?;
            scripts.push((script, job.after.clone()));
        }
        let submit_sh = sbatch::write_submit_script(&self.scripts_dir, &scripts)?;
        observer.step(&format!(
            "{} job scripts in {} (resubmit with {})",
            scripts.len(),
            self.scripts_dir.display(),
            submit_sh.display()
        ));

        let submitted_at = SystemTime::now();
        let jobs_txt = self.scripts_dir.join("jobs.txt");
        let mut listing = String::new();
        let mut jobs: Vec<SubmittedJob> = Vec::with_capacity(graph.jobs.len());
        for ((script, after), job) in scripts.iter().zip(&graph.jobs) {
            let after_ids: Vec<String> = after.iter().map(|&a| jobs[a].id.clone()).collect();
            let id = match sbatch::submit(script, &after_ids) {
                Ok(id) => id,
                Err(e) => {
                    // Half a submission would leave jobs that wait for ones never submitted.
                    let ids: Vec<String> = jobs.iter().map(|j| j.id.clone()).collect();
                    return Err(ClusterError::PartialSubmission {
                        source: Box::new(e),
                        cancelled: ids.len(),
                        cancel_error: sbatch::cancel(&ids).err().map(Box::new),
                    });
                }
            };
            listing.push_str(&format!(
                "{id} {} {} {} {}\n",
                job.name,
                job.tasks(),
                unix_seconds(submitted_at),
                job.output
                    .as_ref()
                    .map_or("-".to_string(), |p| p.display().to_string())
            ));
            // Written after every submission, so that a later one sees what is queued.
            sbatch::write_atomically(&jobs_txt, &listing)?;
            jobs.push(SubmittedJob {
                name: job.name.clone(),
                id,
                array: job.array,
                output: job.output.clone(),
            });
        }
        if jobs.is_empty() {
            return Err(ClusterError::BadOption {
                what: "the job graph",
                expected: "at least one job",
                got: "none".into(),
            });
        }
        Ok(Submission {
            title: graph.title.clone(),
            jobs,
            scripts_dir: self.scripts_dir.clone(),
            submitted_at,
        })
    }
}

/// The submission into `scripts_dir` whose jobs are still queued or running, read back from its
/// `jobs.txt`, for [`wait`] to follow; `None` when there is none (no `jobs.txt`, or every job
/// has ended). `check` runs once jobs are known to be active, before the listing is read (the
/// study checks that the directory holds its plan). A complete listing ends with the job `last`.
pub fn attach(
    scripts_dir: &Path,
    title: &str,
    last: &str,
    check: impl FnOnce() -> Result<()>,
) -> Result<Option<Submission>> {
    let jobs_txt = scripts_dir.join("jobs.txt");
    let Ok(text) = std::fs::read_to_string(&jobs_txt) else {
        return Ok(None);
    };
    // Whether anything is still running comes first, from the ids alone: a listing that a
    // failed submission left half-written, or that an older casx wrote, is only a problem when
    // its jobs are still there to follow.
    let earlier = earlier_jobs(scripts_dir);
    if earlier.is_empty() || !sbatch::queue(&earlier)?.iter().any(QueuedTask::is_active) {
        return Ok(None);
    }
    check()?;
    let mut jobs = Vec::new();
    let mut submitted_at = None;
    for (n, line) in text.lines().enumerate() {
        let bad = |what: String| ClusterError::JobsListing {
            jobs_txt: jobs_txt.clone(),
            line: n + 1,
            what,
        };
        let mut fields = line.splitn(5, ' ');
        let (Some(id), Some(name), Some(tasks), Some(at), Some(output)) = (
            fields.next(),
            fields.next(),
            fields.next(),
            fields.next(),
            fields.next(),
        ) else {
            return Err(bad("fewer than 5 fields".into()));
        };
        let tasks: usize = tasks
            .parse()
            .map_err(|_| bad(format!("TASKS `{tasks}` is not a count")))?;
        let at: u64 = at
            .parse()
            .map_err(|_| bad(format!("SUBMITTED_AT `{at}` is not a number of seconds")))?;
        submitted_at.get_or_insert(at);
        jobs.push(SubmittedJob {
            name: name.to_string(),
            id: id.to_string(),
            // A listing does not say whether a one-task job was an array: one task is judged
            // as a single job, which it is in the study's graph.
            array: (tasks > 1).then_some(tasks),
            output: (output != "-").then(|| PathBuf::from(output)),
        });
    }
    if jobs.last().is_none_or(|j| j.name != last) {
        return Err(ClusterError::IncompleteListing {
            jobs_txt,
            last: last.to_string(),
        });
    }
    Ok(Some(Submission {
        title: title.to_string(),
        jobs,
        scripts_dir: scripts_dir.to_path_buf(),
        submitted_at: std::time::UNIX_EPOCH
            + Duration::from_secs(submitted_at.expect("jobs.txt has a line")),
    }))
}

/// A task's end as [`wait`] saw it.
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
pub fn wait(submission: &Submission, observer: &dyn StudyObserver) -> Result<()> {
    let ids: HashSet<String> = submission.jobs.iter().map(|j| j.id.clone()).collect();
    // (job index, task) -> how it ended, once seen.
    let mut ended: BTreeMap<(usize, Option<usize>), Ended> = BTreeMap::new();
    let total = submission.task_count();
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
                observer.warning(&format!("{e}; asking again"));
                std::thread::sleep(POLL_INTERVAL);
                continue;
            }
            Err(e) => {
                return Err(ClusterError::Following {
                    source: Box::new(e),
                });
            }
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
                    if job
                        .output
                        .as_deref()
                        .is_some_and(|o| written_since(o, submission.submitted_at))
                    {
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
        if let Some(output) = &submission.last().output
            && !written_since(output, submission.submitted_at)
        {
            return Err(ClusterError::NotWritten {
                path: output.clone(),
            });
        }
        return Ok(());
    }
    Err(ClusterError::JobsFailed {
        graph: submission.title.clone(),
        failures,
        cancelled,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Word;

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
    fn a_workers_words_are_quoted_for_the_shell_and_slurms_variables_expand() {
        let invocation = Invocation {
            program: "/opt/casx bin/casx".into(),
            args: vec![
                "solve".into(),
                "--logic".into(),
                "/it's/a.toml".into(),
                "--shard".into(),
                Word::array_index_then("/3"),
                "--layer".into(),
                "0".into(),
                "--threads".into(),
                Word::threads(),
                Word(vec![Piece::Text("a\"$b".into()), Piece::ArrayIndex]),
            ],
            workdir: Some("/work dir".into()),
        };
        assert_eq!(
            shell_command(&invocation),
            "cd '/work dir'\nexec '/opt/casx bin/casx' solve --logic '/it'\\''s/a.toml' --shard \"${SLURM_ARRAY_TASK_ID}/3\" --layer 0 --threads \"${SLURM_CPUS_PER_TASK:-1}\" \"a\\\"\\$b${SLURM_ARRAY_TASK_ID}\""
        );
    }
}
