//! The study's job graph: one job per table (`table-<preset>`) and per set (`set-<name>`) whose
//! file is missing, a job per run (`run-<stem>`; with more than one shard an array of one task
//! per shard of the set, then a `merge-<stem>` job), and `assemble`, which writes the results,
//! figures and report from the finished files through the local run's own path, so they are
//! the local run's bytes. Each job waits for the jobs that make its inputs.

use std::path::Path;
use std::sync::Mutex;
use std::time::SystemTime;

use casx_sim::Shard;
use casx_study::{
    Prepared, StudyObserver, StudyOptions, StudyOutcome, StudyPlan, StudyTask, plan_runs, prepare,
    table_file,
};

use crate::error::{ClusterError, Result, io};
use crate::{Job, JobGraph, RunTask, Slurm, Submission, WorkerCommand};

/// Memory of a job that is not a table's solve when `--mem` is not given: the sets, the
/// simulations and the assembly read the tables through memory maps (page cache, which the
/// kernel reclaims before it fails a job) and hold at most every run's records (about 50 MB in
/// the default study).
pub const JOB_MEMORY: &str = "2G";

/// The memory of a table's solve: the solver's own estimate with a quarter and 512 MiB more
/// (the estimate extrapolates a few hundred states' rows).
fn table_memory(config: &casx_logics::LogicConfig) -> Result<String> {
    let estimate = casx_logics::estimate_memory(config)?;
    let bytes = estimate.total_bytes() + estimate.total_bytes() / 4 + (512 << 20);
    Ok(format!("{}M", bytes.div_ceil(1 << 20)))
}

/// The jobs of the steps whose files are missing, in an order where each job's dependencies
/// come before it; runs in `shards` tasks each. `started_at` is the study's start (the
/// assembly's wall time counts from it).
pub fn graph(
    prepared: &Prepared,
    shards: u64,
    started_at: SystemTime,
) -> Result<JobGraph<StudyTask>> {
    if shards < 1 {
        return Err(ClusterError::BadOption {
            what: "shards per run",
            expected: "at least 1",
            got: shards.to_string(),
        });
    }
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
        let preset = &plan.tables[slot];
        jobs.push(Job {
            mem: Some(table_memory(&config)?),
            output: Some(path),
            ..Job::new(format!("table-{preset}"), StudyTask::Table(preset.clone()))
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
        jobs.push(Job {
            output: Some(path),
            ..Job::new(format!("set-{name}"), StudyTask::Set(name.clone()))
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
        jobs.push(Job {
            array: sharded.then_some(shards as usize),
            after,
            // The merge's file: a sharded run's array is judged by it once Slurm forgets it.
            output: Some(path.clone()),
            ..Job::new(
                format!("run-{stem}"),
                StudyTask::Run {
                    stem: stem.clone(),
                    shard: None,
                },
            )
        });
        if sharded {
            let flown = jobs.len() - 1;
            jobs.push(Job {
                after: vec![flown],
                output: Some(path),
                ..Job::new(
                    format!("merge-{stem}"),
                    StudyTask::Merge {
                        stem: stem.clone(),
                        shards,
                    },
                )
            });
        }
    }
    // The assembly needs every table (the alerting profile), set and run.
    let after: Vec<usize> = (0..jobs.len()).collect();
    jobs.push(Job {
        after,
        output: Some(layout.file("summary.json")),
        ..Job::new(
            "assemble",
            StudyTask::Assemble {
                started_at: Some(started_at),
            },
        )
    });
    Ok(JobGraph {
        title: "study".into(),
        prefix: "casx".into(),
        jobs,
    })
}

/// The task a job's array task does: a run's task `i` of `n` flies shard `i/n`.
pub fn task_of(job: &Job<StudyTask>, index: Option<usize>) -> StudyTask {
    match (&job.task, index, job.array) {
        (StudyTask::Run { stem, .. }, Some(i), Some(n)) => StudyTask::Run {
            stem: stem.clone(),
            shard: Some(Shard {
                index: i as u64,
                count: n as u64,
            }),
        },
        (task, _, _) => task.clone(),
    }
}

/// The local executor of the study's graph: each task through [`casx_study::run_task`], in
/// this process. Keeps the assembly's outcome.
pub struct LocalStudy {
    /// The study (its plan, its directory).
    pub options: StudyOptions,
    /// The assembly's outcome, once it ran.
    pub outcome: Mutex<Option<StudyOutcome>>,
}

impl LocalStudy {
    /// An executor for the study of `options`.
    pub fn new(options: StudyOptions) -> Self {
        Self {
            options,
            outcome: Mutex::new(None),
        }
    }
}

impl RunTask<StudyTask> for LocalStudy {
    fn run_task(
        &self,
        job: &Job<StudyTask>,
        index: Option<usize>,
        observer: &dyn StudyObserver,
    ) -> std::result::Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let outcome = casx_study::run_task(&self.options, &task_of(job, index), observer)?;
        if outcome.is_some() {
            *self.outcome.lock().expect("outcome lock") = outcome;
        }
        Ok(())
    }
}

/// The study's options with its directory made absolute (the jobs find it from wherever they
/// start), the directory created.
pub fn absolute_options(options: &StudyOptions) -> Result<StudyOptions> {
    std::fs::create_dir_all(&options.out).map_err(io("creating", &options.out))?;
    Ok(StudyOptions {
        out: std::fs::canonicalize(&options.out).map_err(io("locating", &options.out))?,
        ..options.clone()
    })
}

/// The study's Slurm directory (`OUT/slurm`).
pub fn scripts_dir(out: &Path) -> std::path::PathBuf {
    out.join("slurm")
}

/// Submits the steps of the study not yet done (and follows them when `slurm.wait`). `options`
/// must be [`absolute_options`]' (the worker's command line is made from them). Refuses while
/// jobs of an earlier submission into the directory are still queued or running.
pub fn submit<W: WorkerCommand<StudyTask>>(
    options: &StudyOptions,
    slurm: &Slurm<W>,
    shards: u64,
    observer: &dyn StudyObserver,
) -> Result<Submission> {
    // Before `prepare` removes the temporaries: they may be a running job's.
    crate::slurm::refuse_if_active(&slurm.scripts_dir)?;
    let prepared = prepare(options, true)?;
    let graph = graph(&prepared, shards, SystemTime::now())?;
    let submission = slurm.submit(&graph, observer)?;
    // The full list is in jobs.txt: a study is about a hundred jobs.
    observer.step(&format!(
        "submitted {} jobs ({} tasks), ids {} .. {} (the assembly), listed in {}",
        submission.jobs.len(),
        submission.task_count(),
        submission.jobs[0].id,
        submission.last().id,
        submission.jobs_txt().display()
    ));
    if slurm.wait {
        crate::slurm::wait(&submission, observer)?;
    }
    Ok(submission)
}

/// How a study run on Slurm ([`run_on_slurm`]) ended for its caller; its `Display` is the
/// summary to print.
#[derive(Debug)]
pub enum SlurmStudy {
    /// An earlier submission into the directory was followed to its end (nothing submitted).
    Followed {
        /// The earlier submission.
        submission: Submission,
        /// Seconds spent following it.
        elapsed_s: f64,
    },
    /// Submitted, not followed (`slurm.wait` false).
    Submitted(Submission),
    /// Submitted and followed to the end.
    Done {
        /// The submission.
        submission: Submission,
        /// Seconds from the submission to the end.
        elapsed_s: f64,
    },
}

impl std::fmt::Display for SlurmStudy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Followed {
                submission,
                elapsed_s,
            } => write!(
                f,
                "study done on Slurm (followed the earlier submission for {elapsed_s:.0} s): {}",
                report(submission).display()
            ),
            Self::Submitted(submission) => write!(
                f,
                "submitted the study to Slurm: {} jobs, the last ({}, the assembly) writes {}\n\
                 follow them with: squeue -j $(cut -d' ' -f1 {} | paste -sd, -)\nlogs: {}",
                submission.jobs.len(),
                submission.last().id,
                report(submission).display(),
                submission.jobs_txt().display(),
                submission.logs().display()
            ),
            Self::Done {
                submission,
                elapsed_s,
            } => write!(
                f,
                "study done on Slurm in {elapsed_s:.0} s: {}",
                report(submission).display()
            ),
        }
    }
}

/// The report a study submission's assembly writes (`OUT/report.html`, `OUT/slurm` the scripts).
fn report(submission: &Submission) -> std::path::PathBuf {
    let out = submission
        .scripts_dir
        .parent()
        .unwrap_or(&submission.scripts_dir);
    out.join("report.html")
}

/// `casx study --backend slurm`: with `slurm.wait`, an earlier submission into the directory
/// that is still queued or running is followed instead of submitting; otherwise the steps not
/// yet done are submitted ([`submit`]) and followed when `slurm.wait`.
pub fn run_on_slurm<W: WorkerCommand<StudyTask>>(
    options: &StudyOptions,
    slurm: &Slurm<W>,
    shards: u64,
    observer: &dyn StudyObserver,
) -> Result<SlurmStudy> {
    let started = std::time::Instant::now();
    if slurm.wait
        && let Some(earlier) = attach(options)?
    {
        observer.step(&format!(
            "following the earlier submission's {} jobs, ids {} .. {} (listed in {}): nothing is submitted",
            earlier.jobs.len(),
            earlier.jobs[0].id,
            earlier.last().id,
            earlier.jobs_txt().display()
        ));
        crate::slurm::wait(&earlier, observer)?;
        return Ok(SlurmStudy::Followed {
            submission: earlier,
            elapsed_s: started.elapsed().as_secs_f64(),
        });
    }
    let submission = submit(options, slurm, shards, observer)?;
    Ok(if slurm.wait {
        SlurmStudy::Done {
            submission,
            elapsed_s: started.elapsed().as_secs_f64(),
        }
    } else {
        SlurmStudy::Submitted(submission)
    })
}

/// The submission into `options.out` whose jobs are still queued or running, for
/// [`crate::slurm::wait`] to follow; `None` when there is none. The directory must hold this
/// study's plan, as for a submission.
pub fn attach(options: &StudyOptions) -> Result<Option<Submission>> {
    let Ok(out) = std::fs::canonicalize(&options.out) else {
        return Ok(None);
    };
    let check_options = StudyOptions {
        out: out.clone(),
        ..options.clone()
    };
    crate::slurm::attach(&scripts_dir(&out), "study", "assemble", || {
        prepare(&check_options, false)?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use casx_study::RunKey;

    fn names(jobs: &[Job<StudyTask>], indices: &[usize]) -> Vec<String> {
        indices.iter().map(|&i| jobs[i].name.clone()).collect()
    }

    fn tiny(out: &Path) -> StudyOptions {
        StudyOptions {
            tiny: true,
            seed: Some(1),
            ..StudyOptions::new(out)
        }
    }

    #[test]
    fn the_graph_has_a_job_per_missing_step_and_each_waits_for_its_inputs() {
        let dir = tempfile::tempdir().unwrap();
        let prepared = prepare(&tiny(&dir.path().join("study")), true).unwrap();
        let graph = graph(&prepared, 2, SystemTime::now()).unwrap();
        let jobs = &graph.jobs;
        // 3 tables, 3 sets, 45 runs of two shards each with their merges, the assembly.
        assert_eq!(jobs.len(), 3 + 3 + 45 * 2 + 1);
        assert_eq!(graph.task_count(), 3 + 3 + 45 * 3 + 1);
        // Every dependency comes before its job.
        for (i, job) in jobs.iter().enumerate() {
            assert!(job.after.iter().all(|&a| a < i), "{}", job.name);
        }
        let find = |jobs: &[Job<StudyTask>], name: &str| {
            jobs.iter()
                .find(|j| j.name == name)
                .unwrap_or_else(|| panic!("no job {name}"))
                .after
                .clone()
        };
        assert_eq!(
            names(jobs, &find(jobs, "run-llcem-ee-vh")),
            ["set-llcem", "table-horizontal-tiny", "table-vertical-tiny"]
        );
        assert_eq!(
            names(jobs, &find(jobs, "run-opsuit-eu-none")),
            ["set-opsuit"]
        );
        assert_eq!(
            names(jobs, &find(jobs, "merge-llcem-ee-vh")),
            ["run-llcem-ee-vh"]
        );
        let run = jobs.iter().find(|j| j.name == "run-llcem-ee-vh").unwrap();
        assert_eq!(run.array, Some(2));
        // Task 1 of the array flies shard 1/2 of the run.
        assert_eq!(
            task_of(run, Some(1)),
            StudyTask::Run {
                stem: "llcem-ee-vh".into(),
                shard: Some(Shard { index: 1, count: 2 })
            }
        );
        let merge = jobs.iter().find(|j| j.name == "merge-llcem-ee-vh").unwrap();
        assert_eq!(
            merge.task,
            StudyTask::Merge {
                stem: "llcem-ee-vh".into(),
                shards: 2
            }
        );
        // A table's solve asks for its estimated memory; the others take the default.
        assert!(jobs[0].mem.as_deref().is_some_and(|m| m.ends_with('M')));
        assert_eq!(jobs[3].mem, None);
        let assemble = jobs.last().unwrap();
        assert_eq!(assemble.name, "assemble");
        assert_eq!(assemble.after.len(), jobs.len() - 1);
        assert_eq!(assemble.output, Some(prepared.layout.file("summary.json")));

        // A step whose file exists is not submitted, and nothing waits for it; unsharded runs
        // have no merge.
        let (vertical, _) = table_file(&prepared, 2).unwrap();
        std::fs::write(&vertical, b"solved elsewhere").unwrap();
        std::fs::write(prepared.layout.set("llcem"), b"generated elsewhere").unwrap();
        std::fs::write(
            prepared.layout.run(&RunKey {
                set: "opsuit".into(),
                equipage: "eu".into(),
                logics: "none".into(),
            }),
            b"flown elsewhere",
        )
        .unwrap();
        let jobs = graph_of(&prepared, 1);
        assert_eq!(jobs.len(), 2 + 2 + 44 + 1);
        assert_eq!(
            names(&jobs, &find(&jobs, "run-llcem-ee-vh")),
            ["table-horizontal-tiny"]
        );
        assert!(jobs.iter().all(|j| j.name != "run-opsuit-eu-none"));
        assert!(jobs.iter().all(|j| !j.name.starts_with("merge-")));
        assert!(jobs.iter().all(|j| j.array.is_none()));
        assert!(super::graph(&prepared, 0, SystemTime::now()).is_err());
    }

    fn graph_of(prepared: &Prepared, shards: u64) -> Vec<Job<StudyTask>> {
        graph(prepared, shards, SystemTime::now()).unwrap().jobs
    }
}
