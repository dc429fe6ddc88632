//! How a cluster job starts `casx`: the sbatch flags, and the command lines of the study's and
//! the sharded solve's workers ([`casx_cluster::WorkerCommand`]; only the CLI knows its flags).

use std::path::{Path, PathBuf};

use anyhow::Context;
use casx_cluster::solve::SolveStep;
use casx_cluster::{Invocation, Job, SbatchOptions, Word, WorkerCommand};
use casx_study::{StudyOptions, StudyTask, operating};
use clap::Args;

/// The sbatch flags shared by the commands with a Slurm backend.
#[derive(Debug, Clone, Default, PartialEq, Args)]
pub struct SbatchFlags {
    /// Slurm: a TOML file of sbatch options (partition, account, time, mem, cpus_per_task, extra).
    #[arg(long, value_name = "FILE.toml")]
    pub sbatch_config: Option<PathBuf>,
    /// Slurm: `--partition`.
    #[arg(long)]
    pub partition: Option<String>,
    /// Slurm: `--account`.
    #[arg(long)]
    pub account: Option<String>,
    /// Slurm: `--time` (e.g. 02:00:00).
    #[arg(long)]
    pub time: Option<String>,
    /// Slurm: `--mem` per job (e.g. 12G; default: estimated for each job).
    #[arg(long)]
    pub mem: Option<String>,
    /// Slurm: `--cpus-per-task` (also each job's threads; default 1).
    #[arg(long)]
    pub cpus_per_task: Option<usize>,
}

impl SbatchFlags {
    /// The options of the TOML file (when given) with the flags' on top.
    pub fn options(&self) -> anyhow::Result<SbatchOptions> {
        let file = match &self.sbatch_config {
            Some(path) => SbatchOptions::from_file(path)?,
            None => SbatchOptions::default(),
        };
        Ok(file.overridden_by(SbatchOptions {
            partition: self.partition.clone(),
            account: self.account.clone(),
            time: self.time.clone(),
            mem: self.mem.clone(),
            cpus_per_task: self.cpus_per_task,
            extra: Vec::new(),
        }))
    }
}

fn absolute(path: &Path) -> anyhow::Result<PathBuf> {
    Ok(casx_cluster::solve::absolute(path)?)
}

/// The `casx study` arguments that give the plan of `options` (the jobs' common arguments).
pub fn study_arguments(options: &StudyOptions) -> anyhow::Result<Vec<String>> {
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

/// `casx study ... --task STEP`: a study job's worker.
pub struct StudyWorker {
    /// The casx binary the jobs run.
    pub casx: PathBuf,
    /// The directory the jobs start in (the submitter's: relative model paths resolve alike).
    pub workdir: PathBuf,
    /// The study's arguments ([`study_arguments`]).
    pub common: Vec<String>,
}

impl StudyWorker {
    /// The worker of the study of `options` (its directory absolute), run by this binary from
    /// this directory.
    pub fn new(options: &StudyOptions) -> anyhow::Result<Self> {
        Ok(Self {
            casx: std::env::current_exe().context("locating the casx binary")?,
            workdir: std::env::current_dir().context("reading the working directory")?,
            common: study_arguments(options)?,
        })
    }
}

impl WorkerCommand<StudyTask> for StudyWorker {
    fn invocation(&self, job: &Job<StudyTask>) -> casx_cluster::Result<Invocation> {
        let mut args: Vec<Word> = self.common.iter().map(|a| Word::from(a.as_str())).collect();
        args.push("--task".into());
        let mut tail: Vec<Word> = Vec::new();
        let task = match &job.task {
            StudyTask::Table(preset) => format!("table:{preset}"),
            StudyTask::Set(name) => format!("set:{name}"),
            StudyTask::Run { stem, shard } => {
                match (job.array, shard) {
                    (Some(n), _) => {
                        tail.push("--shard".into());
                        tail.push(Word::array_index_then(format!("/{n}")));
                    }
                    (None, Some(shard)) => {
                        tail.push("--shard".into());
                        tail.push(shard.to_string().into());
                    }
                    (None, None) => {}
                }
                format!("run:{stem}")
            }
            StudyTask::Merge { stem, shards } => {
                tail.push("--shards".into());
                tail.push(shards.to_string().into());
                format!("merge:{stem}")
            }
            StudyTask::Assemble { started_at } => {
                if let Some(at) = started_at {
                    let seconds = at
                        .duration_since(std::time::UNIX_EPOCH)
                        .map_or(0, |d| d.as_secs());
                    tail.push("--started-at".into());
                    tail.push(seconds.to_string().into());
                }
                "assemble".into()
            }
        };
        args.push(task.into());
        args.extend(tail);
        args.push("--threads".into());
        args.push(Word::threads());
        Ok(Invocation {
            program: self.casx.clone(),
            args,
            workdir: Some(self.workdir.clone()),
        })
    }
}

/// `casx solve --shard ... --layer K` and `--assemble`: a sharded solve's workers.
pub struct SolveWorker {
    /// The casx binary the jobs run.
    pub casx: PathBuf,
    /// The `--logic` argument: a preset name as is, a file by its absolute path.
    pub logic: String,
    /// The work directory (absolute).
    pub work: PathBuf,
    /// The table file (absolute).
    pub out: PathBuf,
    /// The rows cache directory (absolute), passed as given: a node-local directory (the same
    /// path on every node). Slurm does not keep an array task on one node from step to step,
    /// so a task that lands elsewhere finds no file and rebuilds it, never a wrong one.
    pub rows_cache: Option<PathBuf>,
}

impl SolveWorker {
    /// The workers of the solve of `logic` (a preset or a file) in `work` into `out`.
    pub fn new(
        logic: &str,
        work: &Path,
        out: &Path,
        rows_cache: Option<&Path>,
    ) -> anyhow::Result<Self> {
        let logic = if casx_logics::presets::preset(logic).is_ok() {
            logic.to_string()
        } else {
            std::fs::canonicalize(logic)
                .with_context(|| format!("locating {logic}"))?
                .to_string_lossy()
                .into_owned()
        };
        Ok(Self {
            casx: std::env::current_exe().context("locating the casx binary")?,
            logic,
            work: absolute(work)?,
            out: absolute(out)?,
            rows_cache: rows_cache.map(absolute).transpose()?,
        })
    }
}

impl WorkerCommand<SolveStep> for SolveWorker {
    fn invocation(&self, job: &Job<SolveStep>) -> casx_cluster::Result<Invocation> {
        let path = |p: &Path| Word::from(p.to_string_lossy().into_owned());
        let mut args: Vec<Word> = vec!["solve".into(), "--logic".into(), self.logic.clone().into()];
        match job.task {
            SolveStep::Step(step) => {
                args.push("--shard".into());
                args.push(Word::array_index_then(format!("/{}", job.tasks())));
                args.push("--layer".into());
                args.push(step.to_string().into());
                args.push("--work".into());
                args.push(path(&self.work));
                if let Some(dir) = &self.rows_cache {
                    args.push("--rows-cache".into());
                    args.push(path(dir));
                }
                args.push("--threads".into());
                args.push(Word::threads());
            }
            SolveStep::Assemble => {
                args.push("--assemble".into());
                args.push("--work".into());
                args.push(path(&self.work));
                args.push("--out".into());
                args.push(path(&self.out));
            }
        }
        Ok(Invocation {
            program: self.casx.clone(),
            args,
            workdir: None,
        })
    }
}
