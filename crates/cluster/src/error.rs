//! The crate's one error type.

use std::path::PathBuf;

/// An error of casx-cluster: the graph, the job scripts, Slurm's commands or a job run here.
#[derive(Debug, thiserror::Error)]
pub enum ClusterError {
    /// A file or directory could not be read or written.
    #[error("{action} {}: {source}", path.display())]
    Io {
        /// What was being done (`writing`, `creating`, ...).
        action: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A TOML file of sbatch options that does not parse.
    #[error("{}: {message} (expected keys partition, account, time, mem, cpus_per_task, extra)", path.display())]
    SbatchOptions {
        /// The file.
        path: PathBuf,
        /// What the TOML parser said.
        message: String,
    },
    /// A Slurm command that could not be started.
    #[error(
        "running `{program}` (is Slurm installed and on PATH? scripts/slurm-local.sh starts a single-node cluster): {source}"
    )]
    Spawn {
        /// `sbatch`, `squeue` or `scancel`.
        program: &'static str,
        /// The cause.
        source: std::io::Error,
    },
    /// `sbatch` refused a script.
    #[error("sbatch {} failed ({status}){}: {stderr}", script.display(), job.as_ref().map_or(String::new(), |j| format!(" for job {j}")))]
    Sbatch {
        /// The job script.
        script: PathBuf,
        /// sbatch's exit status.
        status: String,
        /// The job id it printed, if any.
        job: Option<String>,
        /// What it printed on stderr.
        stderr: String,
    },
    /// `sbatch` succeeded but printed no job id.
    #[error("sbatch {} printed no job id", script.display())]
    NoJobId {
        /// The job script.
        script: PathBuf,
    },
    /// `squeue` or `scancel` failed.
    #[error("{program} {args} failed: {stderr}")]
    Command {
        /// The program.
        program: &'static str,
        /// Its arguments.
        args: String,
        /// What it printed on stderr.
        stderr: String,
    },
    /// A submission failed part way; the jobs submitted before were cancelled (or not).
    #[error("{source}; {}", match cancel_error {
        None if *cancelled == 0 => "nothing had been submitted before".to_string(),
        None => format!("the {cancelled} jobs submitted before were cancelled"),
        Some(c) => format!("cancelling the {cancelled} jobs submitted before failed too ({c})"),
    })]
    PartialSubmission {
        /// Why the submission stopped.
        source: Box<ClusterError>,
        /// Jobs submitted before it.
        cancelled: usize,
        /// Why they could not be cancelled.
        cancel_error: Option<Box<ClusterError>>,
    },
    /// Jobs of an earlier submission into the directory are still queued or running.
    #[error("{count} jobs of an earlier submission into {} are still queued or running (the first: {first}): wait for them, or cancel them with `scancel $(cut -d' ' -f1 {})`, then submit again", dir.display(), jobs_txt.display())]
    StillQueued {
        /// How many.
        count: usize,
        /// The directory submitted into.
        dir: PathBuf,
        /// The first one's id.
        first: String,
        /// The listing of the earlier submission.
        jobs_txt: PathBuf,
    },
    /// A line of `jobs.txt` that cannot be read while its jobs are still queued.
    #[error("{} line {line}: {what} (expected `ID NAME TASKS SUBMITTED_AT OUTPUT`; its jobs are still queued or running, but a jobs.txt written by an older casx cannot be followed: use squeue)", jobs_txt.display())]
    JobsListing {
        /// The listing.
        jobs_txt: PathBuf,
        /// 1-based line.
        line: usize,
        /// What is wrong with it.
        what: String,
    },
    /// `jobs.txt` without its last job while jobs are still queued: a submission under way.
    #[error("{} does not end with the job `{last}`, and some of its jobs are still queued or running: a submission may be under way; wait for it, or cancel them with `scancel $(cut -d' ' -f1 {})`", jobs_txt.display(), jobs_txt.display())]
    IncompleteListing {
        /// The listing.
        jobs_txt: PathBuf,
        /// The name of the job a complete listing ends with.
        last: String,
    },
    /// Some jobs failed (and others were cancelled after them).
    #[error("the {graph}'s Slurm jobs did not all succeed:\n  {}{}\nthe finished steps' files are kept: submit again with the same options to run what is missing", failures.join("\n  "), if cancelled.is_empty() { String::new() } else { format!("\n  cancelled because a job they need failed: {}", cancelled.join(", ")) })]
    JobsFailed {
        /// The graph (`study`, `sharded solve of horizontal`).
        graph: String,
        /// Each failed task with its log's error line.
        failures: Vec<String>,
        /// The tasks Slurm cancelled because a job they need failed.
        cancelled: Vec<String>,
    },
    /// Every job ended but the last one's file is not there.
    #[error("every job ended but {} was not written", path.display())]
    NotWritten {
        /// The file the last job makes.
        path: PathBuf,
    },
    /// `squeue` kept failing while jobs were followed.
    #[error("following the Slurm jobs: {source}")]
    Following {
        /// The last failure.
        source: Box<ClusterError>,
    },
    /// A graph option out of range.
    #[error("{what}: expected {expected}, got {got}")]
    BadOption {
        /// The option.
        what: &'static str,
        /// What is accepted.
        expected: &'static str,
        /// What was given.
        got: String,
    },
    /// A job run in this process (the local backend) failed.
    #[error("{job}: {source}")]
    Job {
        /// The job (with its array task).
        job: String,
        /// Why.
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The study library refused (a plan, a directory, a step).
    #[error(transparent)]
    Study(Box<casx_study::StudyError>),
    /// The logics library refused (a configuration, a sharded step).
    #[error(transparent)]
    Logics(Box<casx_logics::LogicsError>),
}

impl From<casx_study::StudyError> for ClusterError {
    fn from(e: casx_study::StudyError) -> Self {
        ClusterError::Study(Box::new(e))
    }
}

impl From<casx_logics::LogicsError> for ClusterError {
    fn from(e: casx_logics::LogicsError) -> Self {
        ClusterError::Logics(Box::new(e))
    }
}

/// The crate's result type.
pub type Result<T, E = ClusterError> = std::result::Result<T, E>;

/// An I/O error with the file and what was being done.
pub(crate) fn io(
    action: &'static str,
    path: &std::path::Path,
) -> impl FnOnce(std::io::Error) -> ClusterError {
    let path = path.to_path_buf();
    move |source| ClusterError::Io {
        action,
        path,
        source,
    }
}
