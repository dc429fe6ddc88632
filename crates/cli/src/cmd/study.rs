//! `casx study`: a whole study from a spec (the built-in `paper` by default; the library
//! `casx_study`), and `casx study spec show NAME`.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::{Args, Subcommand, ValueEnum};

use crate::worker::{SbatchFlags, StudyWorker};
use casx_study::{StudyOptions, StudyTask};

/// Arguments of `casx study`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct StudyArgs {
    /// `spec show NAME`: print a built-in spec.
    #[command(subcommand)]
    pub command: Option<StudyCommand>,
    /// The study spec: a built-in one (paper, paper-quick, paper-tiny, held, held-quick,
    /// held-tiny; `casx study spec show NAME` prints it) or a spec TOML file. Default: paper.
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub spec: Option<String>,
    /// Output directory (created; rerunning with the same options resumes it).
    #[arg(long, value_name = "DIR", default_value = "casx-study")]
    pub out: PathBuf,
    /// The quick variant of the built-in spec (`paper-quick`): smaller tables and sets (about 1
    /// minute on 2 cores).
    #[arg(long, conflicts_with = "tiny")]
    pub quick: bool,
    /// The tiny variant of the built-in spec (`paper-tiny`): the tiny presets and a few hundred
    /// encounters per set, a check of the machinery whose numbers mean nothing (seconds).
    #[arg(long)]
    pub tiny: bool,
    /// Encounters of the spec's set `llcem` (the paper's importance-sampled `llcem-close`).
    #[arg(long, value_name = "N")]
    pub n_llcem: Option<u64>,
    /// Encounters of the spec's set `opsuit`.
    #[arg(long, value_name = "N")]
    pub n_opsuit: Option<u64>,
    /// Encounters of the spec's set `hovering`.
    #[arg(long, value_name = "N")]
    pub n_hovering: Option<u64>,
    /// Master seed of the sets, the simulations and the bootstrap (default: the spec's, 1 in
    /// the built-in ones).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Directory holding the MIT LL model files (else $CASX_MODEL_DIR, ../shared, the user cache,
    /// then a download).
    #[arg(long, value_name = "DIR")]
    pub model_dir: Option<PathBuf>,
    /// The logics' settings: default (the spec's `operating_points`, the presets' own in the
    /// built-in specs), paper (for each logic, the point of the sweep shipped in the repository
    /// whose OpSuit alert rate is nearest the paper's) or the operating_points.json files of
    /// casx sweeps (comma-separated, one per logic).
    #[arg(
        long,
        value_name = "default|paper|FILE.json",
        default_value = "default"
    )]
    pub operating_point: String,
    /// The pilot's response delays for every logic: `FIRST,SUBSEQUENT` in seconds (the default
    /// is the classic ACAS X pilot, `5,3`; `0,0` is an automated response) or `markov`.
    /// Operating points come from sweeps flown with the same pilot.
    #[arg(long, value_name = "FIRST,SUBSEQUENT|markov", default_value = "5,3")]
    pub pilot_delay: String,
    /// The built-in spec's logics: `paper` (the paper's speed, horizontal and vertical logics) or
    /// `held` (their variants that hold their advisories: `speed-hold`, `horizontal-hold`,
    /// `vertical-hold`; with `--operating-point paper`, at the points of their shipped sweeps).
    /// An alias of `--spec held`.
    #[arg(long, value_name = "paper|held", default_value = "paper")]
    pub logics: String,
    /// Where the steps run: `local` (in this process) or `slurm` (a job per table and set, a job
    /// array per run, then the assembly; scripts in DIR/slurm).
    #[arg(long, value_enum, default_value_t = Backend::Local)]
    pub backend: Backend,
    /// Slurm: simulation tasks per run (each flies a contiguous share of the set; a merge job
    /// joins them).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub shards: u64,
    /// Slurm: follow the jobs until all have ended, with progress lines, and fail naming a
    /// failed task (without it: print the job ids and return). When an earlier submission into
    /// DIR is still queued or running, follow it instead of submitting.
    #[arg(long)]
    pub wait: bool,
    /// Slurm: the sbatch options of every job.
    #[command(flatten)]
    pub sbatch: SbatchFlags,
    /// Run one step of the study on its own, as the Slurm jobs do: table:PRESET, set:NAME,
    /// run:RUN (e.g. run:llcem-eu-svh, with --shard I/N for one shard), merge:RUN (with
    /// --shards N) or assemble.
    #[arg(long, value_name = "STEP", conflicts_with = "wait")]
    pub task: Option<String>,
    /// With `--task run:RUN`: fly shard I of N (into DIR/runs/shards/RUN/I-of-N.csv).
    #[arg(long, value_name = "I/N", requires = "task")]
    pub shard: Option<String>,
    /// With `--task assemble`: when the study began (seconds since the Unix epoch; the Slurm
    /// submission's), for the report's wall time.
    #[arg(long, value_name = "SECONDS", requires = "task")]
    pub started_at: Option<u64>,
}

/// The subcommands of `casx study`.
#[derive(Debug, Subcommand)]
pub enum StudyCommand {
    /// Study specs.
    Spec {
        /// What to do with them.
        #[command(subcommand)]
        action: SpecAction,
    },
}

/// `casx study spec ...`.
#[derive(Debug, Subcommand)]
pub enum SpecAction {
    /// Print a built-in spec (commented TOML; `> my.toml`, edit, `casx study --spec my.toml`).
    Show {
        /// paper, paper-quick, paper-tiny, held, held-quick or held-tiny.
        name: String,
    },
}

/// Where `casx study` runs its steps.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// In this process.
    Local,
    /// As Slurm jobs.
    Slurm,
}

impl StudyArgs {
    /// The study's options (what the plan is made from).
    pub fn options(&self) -> anyhow::Result<StudyOptions> {
        if self.spec.is_some() {
            anyhow::ensure!(
                !self.quick && !self.tiny && self.logics == "paper",
                "--spec names the whole study: it does not go with --quick, --tiny or --logics (the built-in specs paper-quick, paper-tiny, held, ... are their variants)"
            );
        }
        for (flag, n) in [
            ("--n-llcem", self.n_llcem),
            ("--n-opsuit", self.n_opsuit),
            ("--n-hovering", self.n_hovering),
        ] {
            let max = casx_encounters::MAX_SET_ENCOUNTERS;
            if let Some(n) = n {
                anyhow::ensure!((1..=max).contains(&n), "{flag} must be 1 to {max}, got {n}");
            }
        }
        let mut options = StudyOptions {
            out: self.out.clone(),
            quick: self.quick,
            tiny: self.tiny,
            n_llcem: self.n_llcem,
            n_opsuit: self.n_opsuit,
            n_hovering: self.n_hovering,
            seed: self.seed,
            threads: self.threads,
            model_dir: self.model_dir.clone(),
            operating_point: casx_study::OperatingPointChoice::parse(&self.operating_point),
            pilot_delay: super::simulate::parse_pilot_delay(&self.pilot_delay)?,
            logics: casx_study::LogicFamily::parse(&self.logics)?,
            spec: None,
        };
        if let Some(name) = &self.spec {
            options.choose_spec(name).context("--spec")?;
        }
        Ok(options)
    }
}

/// Run `casx study`.
pub fn run(args: StudyArgs) -> anyhow::Result<()> {
    if let Some(StudyCommand::Spec {
        action: SpecAction::Show { name },
    }) = &args.command
    {
        crate::out!("{}", casx_study::spec::builtin_text(name)?)?;
        return Ok(());
    }
    let options = args.options()?;
    // Bad input is refused before any work: the plan (spec, logics, operating points) first.
    casx_study::StudyPlan::new(&options)?;
    let observer = crate::progress::StepLines::default();
    if args.backend == Backend::Slurm {
        anyhow::ensure!(
            args.task.is_none(),
            "--task runs one step here; it does not go with --backend slurm"
        );
        anyhow::ensure!(
            args.threads.is_none(),
            "--threads is the local run's; on Slurm each job has --cpus-per-task threads"
        );
        return slurm(&options, &args.sbatch, args.shards, args.wait, &observer);
    }
    anyhow::ensure!(
        !args.wait && args.sbatch == SbatchFlags::default(),
        "--wait and the sbatch options go with --backend slurm"
    );
    anyhow::ensure!(
        args.shards == 1
            || args
                .task
                .as_deref()
                .is_some_and(|t| t.starts_with("merge:")),
        "--shards goes with --backend slurm (or --task merge:RUN)"
    );
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = options.threads {
        anyhow::ensure!(n >= 1, "--threads must be at least 1");
        pool = pool.num_threads(n);
    }
    let pool = pool.build()?;
    let outcome = match &args.task {
        Some(text) => {
            let task = parse_task(
                text,
                args.shard.as_deref(),
                Some(args.shards),
                args.started_at,
            )?;
            let outcome = pool.install(|| {
                casx_study::run_task(&options, &task, &observer).map_err(anyhow::Error::from)
            })?;
            observer.finish_bar();
            match outcome {
                Some(outcome) => outcome,
                None => {
                    crate::outln!("study step {text} done")?;
                    return Ok(());
                }
            }
        }
        None => {
            pool.install(|| casx_study::run(&options, &observer).map_err(anyhow::Error::from))?
        }
    };
    observer.finish_bar();
    crate::outln!("{outcome}")?;
    Ok(())
}

/// `--backend slurm`: submit, then follow the jobs (`--wait`) or say how to.
fn slurm(
    options: &StudyOptions,
    flags: &SbatchFlags,
    shards: u64,
    wait: bool,
    observer: &crate::progress::StepLines,
) -> anyhow::Result<()> {
    let options = casx_cluster::study::absolute_options(options)?;
    let backend = casx_cluster::Slurm {
        worker: StudyWorker::new(&options)?,
        sbatch: flags.options()?,
        default_mem: Some(casx_cluster::study::JOB_MEMORY.into()),
        scripts_dir: casx_cluster::study::scripts_dir(&options.out),
        wait,
    };
    let outcome = casx_cluster::study::run_on_slurm(&options, &backend, shards, observer)?;
    crate::outln!("{outcome}")?;
    Ok(())
}

/// Parses `--task` (with `--shard` for a run, `--shards` for a merge and `--started-at`,
/// seconds since the Unix epoch, for the assembly).
pub fn parse_task(
    text: &str,
    shard: Option<&str>,
    shards: Option<u64>,
    started_at: Option<u64>,
) -> anyhow::Result<StudyTask> {
    let (kind, name) = text.split_once(':').unwrap_or((text, ""));
    let named = |what: &str| -> anyhow::Result<String> {
        anyhow::ensure!(
            !name.is_empty(),
            "--task {kind}:NAME: the {what} is missing"
        );
        Ok(name.to_string())
    };
    let task = match kind {
        "table" => StudyTask::Table(named("preset")?),
        "set" => StudyTask::Set(named("set")?),
        "run" => StudyTask::Run {
            stem: named("run")?,
            shard: shard
                .map(|s| s.parse::<casx_sim::Shard>().context("--shard"))
                .transpose()?,
        },
        "merge" => StudyTask::Merge {
            stem: named("run")?,
            shards: shards.context("--task merge:RUN needs --shards N")?,
        },
        "assemble" => StudyTask::Assemble {
            started_at: started_at
                .map(|s| std::time::UNIX_EPOCH + std::time::Duration::from_secs(s)),
        },
        _ => anyhow::bail!(
            "--task `{text}`: expected table:PRESET, set:NAME, run:RUN [--shard I/N], merge:RUN --shards N or assemble"
        ),
    };
    if shard.is_some() && !matches!(task, StudyTask::Run { .. }) {
        anyhow::bail!("--shard goes with --task run:RUN");
    }
    Ok(task)
}
