//! The sharded solve's job graph: one job array per step (warm-up iterations, then tau
//! layers), `shards` tasks each, every step after the one before (`afterok`), then the
//! assembly into the table; and the sharded solve's modes as `casx solve` runs them: the whole
//! solve in this process ([`run_local`]), its plan ([`plan_report`]), its Slurm backend
//! ([`slurm_backend`]) and submission ([`submit`]).

use std::path::{Path, PathBuf};

use casx_logics::LogicConfig;
use casx_mdp::sharded::{self, Shard};
use casx_study::StudyObserver;

use crate::error::{ClusterError, Result, io};
use crate::{
    Backend, Job, JobGraph, Local, RunTask, SbatchOptions, Slurm, Submission, WorkerCommand,
};

/// One job of a sharded solve.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveStep {
    /// Step `K` (warm-up iterations first, then the tau layers), one shard per array task.
    Step(usize),
    /// The finished steps joined into the table.
    Assemble,
}

/// The graph of a sharded solve of `config` in `shards` shards per step, assembled into `out`.
pub fn graph(config: &LogicConfig, shards: usize, out: &Path) -> Result<JobGraph<SolveStep>> {
    if shards < 1 {
        return Err(ClusterError::BadOption {
            what: "shards per step",
            expected: "at least 1",
            got: shards.to_string(),
        });
    }
    let (_, options, _) = casx_logics::sharded::setup(config)?;
    let steps = sharded::step_count(&options);
    let mut jobs: Vec<Job<SolveStep>> = (0..steps)
        .map(|step| Job {
            array: Some(shards),
            after: step.checked_sub(1).into_iter().collect(),
            ..Job::new(format!("step-{step:04}"), SolveStep::Step(step))
        })
        .collect();
    jobs.push(Job {
        after: steps.checked_sub(1).into_iter().collect(),
        single_threaded: true,
        output: Some(out.to_path_buf()),
        ..Job::new("assemble", SolveStep::Assemble)
    });
    Ok(JobGraph {
        title: format!("sharded solve of {}", config.name()),
        prefix: format!("casx-{}", config.name()),
        jobs,
    })
}

/// The local executor of a sharded solve: each shard of each step, then the assembly, here.
#[derive(Debug, Clone)]
pub struct LocalSolve {
    /// The logic.
    pub config: LogicConfig,
    /// The work directory.
    pub work: PathBuf,
    /// The table file.
    pub out: PathBuf,
    /// The rows cache directory (see `casx_mdp::sharded::solve_shard_cached`).
    pub rows_cache: Option<PathBuf>,
}

impl RunTask<SolveStep> for LocalSolve {
    fn run_task(
        &self,
        job: &Job<SolveStep>,
        index: Option<usize>,
        _: &dyn StudyObserver,
    ) -> std::result::Result<(), Box<dyn std::error::Error + Send + Sync>> {
        match job.task {
            SolveStep::Step(step) => {
                let shard = Shard {
                    index: index.unwrap_or(0),
                    count: job.tasks(),
                };
                casx_logics::sharded::solve_shard_cached(
                    &self.config,
                    &self.work,
                    step,
                    shard,
                    self.rows_cache.as_deref(),
                    &mut casx_mdp::solver::NoObserver,
                )?;
            }
            SolveStep::Assemble => {
                casx_logics::sharded::assemble(&self.config, &self.work, &self.out)?;
            }
        }
        Ok(())
    }
}

/// A worker's memory for `config` with `threads` threads, from the solver's plan (two sample
/// chunks): Slurm's `--mem` default for the steps.
pub fn worker_memory(config: &LogicConfig, threads: usize) -> Result<String> {
    let (_, plan) = casx_logics::sharded::plan(config, 2, threads)?;
    Ok(format!("{}M", plan.worker_memory_bytes.div_ceil(1 << 20)))
}

/// Solves `config` sharded in this process: the graph of `shards` shards per step, each task
/// run here by the [`Local`] backend in the work directory `work` (rows cached in `rows_cache`
/// when given), assembled into `out`. Returns the number of steps.
pub fn run_local(
    config: &LogicConfig,
    work: &Path,
    out: &Path,
    shards: usize,
    rows_cache: Option<&Path>,
    observer: &dyn StudyObserver,
) -> Result<usize> {
    let graph = graph(config, shards, out)?;
    let backend = Local {
        executor: LocalSolve {
            config: config.clone(),
            work: work.to_path_buf(),
            out: out.to_path_buf(),
            rows_cache: rows_cache.map(Path::to_path_buf),
        },
    };
    backend.execute(&graph, observer)?;
    Ok(graph.jobs.len() - 1)
}

/// The plan of a sharded solve of `config` on `shards` workers of `threads` threads (from
/// `sample_chunks` chunks' real backups), as text; also written to `work/plan.txt` when a work
/// directory is given (created if needed).
pub fn plan_report(
    config: &LogicConfig,
    sample_chunks: usize,
    threads: usize,
    shards: usize,
    work: Option<&Path>,
) -> Result<String> {
    let started = std::time::Instant::now();
    let (sample, plan) = casx_logics::sharded::plan(config, sample_chunks, threads)?;
    let (_, options, _) = casx_logics::sharded::setup(config)?;
    let text = casx_logics::sharded::plan_text(
        config.name(),
        &sample,
        &plan,
        options.warm_start_iterations,
        threads,
        shards,
        started.elapsed().as_secs_f64(),
    );
    if let Some(work) = work {
        std::fs::create_dir_all(work).map_err(io("creating", work))?;
        let path = work.join("plan.txt");
        std::fs::write(&path, &text).map_err(io("writing", &path))?;
    }
    Ok(text)
}

/// The Slurm backend of a sharded solve in `work` (scripts in `work/slurm`): every job with
/// `sbatch`, whose memory defaults to the plan's worker memory ([`worker_memory`]) for its
/// `--cpus-per-task`.
pub fn slurm_backend<W>(
    config: &LogicConfig,
    worker: W,
    work: &Path,
    mut sbatch: SbatchOptions,
    wait: bool,
) -> Result<Slurm<W>> {
    if sbatch.mem.is_none() {
        let cpus = sbatch.cpus_per_task.unwrap_or(1);
        sbatch.mem = Some(worker_memory(config, cpus)?);
    }
    Ok(Slurm {
        scripts_dir: work.join("slurm"),
        worker,
        sbatch,
        default_mem: None,
        wait,
    })
}

/// Prepares the work directory `work` and submits the solve's graph (scripts in `work/slurm`,
/// which `slurm.scripts_dir` must be); follows it when `slurm.wait`.
pub fn submit<W: WorkerCommand<SolveStep>>(
    config: &LogicConfig,
    work: &Path,
    shards: usize,
    out: &Path,
    slurm: &Slurm<W>,
    observer: &dyn StudyObserver,
) -> Result<Submission> {
    casx_logics::sharded::prepare(config, work)?;
    let graph = graph(config, shards, out)?;
    let submission = slurm.submit(&graph, observer)?;
    if slurm.wait {
        crate::slurm::wait(&submission, observer)?;
    }
    Ok(submission)
}

/// `path` made absolute against the working directory (the jobs start elsewhere).
pub fn absolute(path: &Path) -> Result<PathBuf> {
    Ok(if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()
            .map_err(io("reading the working directory for", path))?
            .join(path)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Backend, Executed, Local};

    fn tiny() -> LogicConfig {
        casx_logics::presets::load("horizontal-tiny").unwrap()
    }

    #[test]
    fn the_graph_is_a_chain_of_step_arrays_then_the_assembly() {
        let config = tiny();
        let (_, options, _) = casx_logics::sharded::setup(&config).unwrap();
        let steps = sharded::step_count(&options);
        let graph = graph(&config, 3, Path::new("/t/table.casxq")).unwrap();
        assert_eq!(graph.jobs.len(), steps + 1);
        assert_eq!(graph.task_count(), 3 * steps + 1);
        for (i, job) in graph.jobs[..steps].iter().enumerate() {
            assert_eq!(job.name, format!("step-{i:04}"));
            assert_eq!((job.task, job.array), (SolveStep::Step(i), Some(3)));
            assert_eq!(job.after, i.checked_sub(1).into_iter().collect::<Vec<_>>());
        }
        let assemble = graph.jobs.last().unwrap();
        assert_eq!(assemble.task, SolveStep::Assemble);
        assert_eq!(assemble.after, vec![steps - 1]);
        assert!(assemble.single_threaded);
        assert_eq!(
            assemble.output.as_deref(),
            Some(Path::new("/t/table.casxq"))
        );
        assert!(super::graph(&config, 0, Path::new("x")).is_err());
    }

    #[test]
    fn the_local_backend_solves_the_graph_bitwise_as_the_in_memory_solve() {
        let config = tiny();
        let dir = tempfile::tempdir().unwrap();
        let work = dir.path().join("work");
        let out = dir.path().join("sharded.casxq");
        casx_logics::sharded::prepare(&config, &work).unwrap();
        let local = Local {
            executor: LocalSolve {
                config: config.clone(),
                work,
                out: out.clone(),
                rows_cache: None,
            },
        };
        let graph = graph(&config, 2, &out).unwrap();
        assert!(matches!(
            local.execute(&graph, &crate::tests::Quiet),
            Ok(Executed::Finished)
        ));
        let whole = dir.path().join("whole.casxq");
        casx_logics::solve(&config, u64::MAX, &mut casx_mdp::solver::NoObserver)
            .unwrap()
            .table
            .write(&whole)
            .unwrap();
        assert!(std::fs::read(&out).unwrap() == std::fs::read(&whole).unwrap());
    }
}
