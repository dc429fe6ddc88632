//! casx-cluster: cluster execution of the study's steps and of the sharded solve's steps.
//!
//! A run is a [`JobGraph`]: jobs (some of them arrays of tasks) with `afterok` dependencies,
//! each carrying a typed task (a [`casx_study::StudyTask`], a [`solve::SolveStep`]). The graph
//! is executed by one [`Backend`], chosen once per run:
//!
//! - [`Local`] runs the jobs in this process, in order, through a [`RunTask`] executor (the
//!   study's [`casx_study::run_task`], the sharded solve's steps);
//! - [`Slurm`] writes one job script per job, a `submit.sh` to resubmit by hand and the
//!   submitted ids (`jobs.txt`), submits with `sbatch` and (optionally) follows the jobs with
//!   `squeue` ([`slurm::wait`]).
//!
//! The library never builds a `casx` command line itself: the caller (the CLI) hands the Slurm
//! backend a [`WorkerCommand`] that turns a job's task into the worker's program and
//! arguments. Nothing here prints: progress goes to a [`casx_study::StudyObserver`].
#![forbid(unsafe_code)]

use std::path::PathBuf;

pub mod error;
pub mod sbatch;
pub mod slurm;
pub mod solve;
pub mod study;

pub use error::{ClusterError, Result};
pub use sbatch::SbatchOptions;
pub use slurm::{Slurm, Submission, SubmittedJob};

use casx_study::StudyObserver;

/// One job of a graph.
#[derive(Debug, Clone, PartialEq)]
pub struct Job<T> {
    /// Its name, unique in the graph (the script's stem: `table-speed`, `step-0003`, `assemble`).
    pub name: String,
    /// What it does.
    pub task: T,
    /// Array tasks (`None`: a single job). Task `i` of `n` is shard `i/n` of the job's work.
    pub array: Option<usize>,
    /// The jobs (indices, all earlier in the graph) that must succeed before it starts.
    pub after: Vec<usize>,
    /// Its memory (Slurm's format, `12G`) when it needs more than the backend's default.
    pub mem: Option<String>,
    /// Runs on one thread whatever the backend gives the others (an assembly).
    pub single_threaded: bool,
    /// The file it makes; once Slurm has forgotten the job, its presence (written after the
    /// submission) says it succeeded.
    pub output: Option<PathBuf>,
}

impl<T> Job<T> {
    /// A single job with no dependencies, default memory and no known output.
    pub fn new(name: impl Into<String>, task: T) -> Self {
        Self {
            name: name.into(),
            task,
            array: None,
            after: Vec::new(),
            mem: None,
            single_threaded: false,
            output: None,
        }
    }

    /// Its tasks (1 for a single job).
    pub fn tasks(&self) -> usize {
        self.array.unwrap_or(1)
    }
}

/// Jobs in an order where each job's dependencies come before it.
#[derive(Debug, Clone, PartialEq)]
pub struct JobGraph<T> {
    /// What the graph does (`study`, `sharded solve of horizontal-tiny`): in messages.
    pub title: String,
    /// The Slurm job-name prefix (`casx`, `casx-horizontal-tiny`).
    pub prefix: String,
    /// The jobs.
    pub jobs: Vec<Job<T>>,
}

impl<T> JobGraph<T> {
    /// Every task of every job.
    pub fn task_count(&self) -> usize {
        self.jobs.iter().map(Job::tasks).sum()
    }
}

/// One piece of a worker's argument.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Piece {
    /// Literal text.
    Text(String),
    /// The array task's index (`$SLURM_ARRAY_TASK_ID` on Slurm).
    ArrayIndex,
    /// The threads the job has (`$SLURM_CPUS_PER_TASK` on Slurm).
    Threads,
}

/// One argument of a worker's command line, made of pieces (`--shard` `<index>/3`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Word(pub Vec<Piece>);

impl Word {
    /// The array task's index followed by `suffix` (`0/3`, `1/3`, ...).
    pub fn array_index_then(suffix: impl Into<String>) -> Self {
        Word(vec![Piece::ArrayIndex, Piece::Text(suffix.into())])
    }
    /// The job's thread count.
    pub fn threads() -> Self {
        Word(vec![Piece::Threads])
    }
}

impl From<&str> for Word {
    fn from(text: &str) -> Self {
        Word(vec![Piece::Text(text.to_string())])
    }
}

impl From<String> for Word {
    fn from(text: String) -> Self {
        Word(vec![Piece::Text(text)])
    }
}

/// How a worker is started: a program, its arguments, and where it starts.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Invocation {
    /// The program (the `casx` binary).
    pub program: PathBuf,
    /// Its arguments.
    pub args: Vec<Word>,
    /// The directory it starts in (`None`: wherever the scheduler starts it).
    pub workdir: Option<PathBuf>,
}

/// Turns a job into the command line of the process that does it: implemented by the caller
/// that knows the command line (the CLI), so this crate never spells a flag.
pub trait WorkerCommand<T> {
    /// The worker of `job` (for an array, one command with [`Piece::ArrayIndex`] in it).
    fn invocation(&self, job: &Job<T>) -> Result<Invocation>;
}

/// Does one task in this process: the local backend's executor.
pub trait RunTask<T> {
    /// Runs `job` (task `index` of its array, `None` for a single job).
    fn run_task(
        &self,
        job: &Job<T>,
        index: Option<usize>,
        observer: &dyn StudyObserver,
    ) -> std::result::Result<(), Box<dyn std::error::Error + Send + Sync>>;
}

/// What a backend did with a graph.
#[derive(Debug, Clone)]
pub enum Executed {
    /// Every job ran to its end here.
    Finished,
    /// The jobs were submitted (and followed to their end when asked).
    Submitted(Submission),
}

/// Runs a graph: the one backend trait, with the implementations [`Local`] and [`Slurm`].
pub trait Backend<T> {
    /// Runs (or submits) every job of `graph`, each after the jobs it needs.
    fn execute(&self, graph: &JobGraph<T>, observer: &dyn StudyObserver) -> Result<Executed>;
}

/// The local backend: every task in this process, in the graph's order (which puts each job
/// after the jobs it needs), through `executor`.
#[derive(Debug, Clone)]
pub struct Local<E> {
    /// Runs each task.
    pub executor: E,
}

impl<T, E: RunTask<T>> Backend<T> for Local<E> {
    fn execute(&self, graph: &JobGraph<T>, observer: &dyn StudyObserver) -> Result<Executed> {
        let total = graph.task_count() as u64;
        let mut done = 0u64;
        for job in &graph.jobs {
            let indices: Vec<Option<usize>> = match job.array {
                Some(n) => (0..n).map(Some).collect(),
                None => vec![None],
            };
            for index in indices {
                self.executor
                    .run_task(job, index, observer)
                    .map_err(|source| ClusterError::Job {
                        job: match index {
                            Some(i) => format!("{} task {i}", job.name),
                            None => job.name.clone(),
                        },
                        source,
                    })?;
                done += 1;
                observer.progress(done, total);
            }
        }
        Ok(Executed::Finished)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    struct Recorder(Mutex<Vec<String>>);

    impl RunTask<&'static str> for Recorder {
        fn run_task(
            &self,
            job: &Job<&'static str>,
            index: Option<usize>,
            _: &dyn StudyObserver,
        ) -> std::result::Result<(), Box<dyn std::error::Error + Send + Sync>> {
            if job.task == "fail" {
                return Err("it broke".into());
            }
            self.0.lock().unwrap().push(format!(
                "{}{}",
                job.task,
                index.map_or(String::new(), |i| i.to_string())
            ));
            Ok(())
        }
    }

    pub(crate) struct Quiet;
    impl StudyObserver for Quiet {
        fn step(&self, _: &str) {}
    }

    #[test]
    fn the_local_backend_runs_every_task_in_order_and_names_a_failed_one() {
        let mut graph = JobGraph {
            title: "test".into(),
            prefix: "t".into(),
            jobs: vec![Job::new("a", "a"), Job::new("b", "b"), Job::new("c", "c")],
        };
        graph.jobs[1].array = Some(3);
        graph.jobs[2].after = vec![0, 1];
        assert_eq!(graph.task_count(), 5);
        let local = Local {
            executor: Recorder(Mutex::new(Vec::new())),
        };
        assert!(matches!(
            local.execute(&graph, &Quiet),
            Ok(Executed::Finished)
        ));
        assert_eq!(
            *local.executor.0.lock().unwrap(),
            ["a", "b0", "b1", "b2", "c"]
        );

        graph.jobs[1].task = "fail";
        graph.jobs[1].name = "broken".into();
        let err = local.execute(&graph, &Quiet).unwrap_err().to_string();
        assert_eq!(err, "broken task 0: it broke");
    }
}
