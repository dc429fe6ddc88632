//! `casx stress`: search encounters for their most likely NMACs (`casx_stress`: MCTS, the
//! cross-entropy method, Monte Carlo) and write the failures (`failures.csv`, `summary.json`,
//! `failures.casxe` that `casx simulate` replays), and the most likely failure's trace and page.
//! Each encounter's results are written as it finishes (`encounters/<index>.json`, with the
//! run's fingerprint); a rerun reuses those that parse and match, and redoes the others.

use anyhow::{Context, bail};
use casx_encounters::SetReader;
use casx_stress::resume::select_indices;
use casx_stress::run::{StressRun, check_searchable_set};
use casx_stress::{EncounterResult, Method, SearchSettings, StressObserver};
use clap::Args;
use std::path::PathBuf;

use super::flight::{FlightArgs, STRESS_HELP, help_from};

/// Arguments of `casx stress`.
#[derive(Debug, Args)]
#[command(mut_args(help_from(STRESS_HELP)))]
pub struct StressArgs {
    /// The encounter-set file (`.casxe`).
    #[arg(long, value_name = "FILE")]
    pub encounters: PathBuf,
    /// The encounters searched: an index `I`, `I..J` (from I to J - 1), or a comma list of them.
    #[arg(long, value_name = "I[..J][,...]")]
    pub index: String,
    /// The logics flown and the simulation settings.
    #[command(flatten)]
    pub flight: FlightArgs,
    /// Directory holding the solved tables (as for `casx simulate`).
    #[arg(long, value_name = "DIR")]
    pub tables: PathBuf,
    /// Simulations per encounter and method.
    #[arg(long, value_name = "N")]
    pub budget: u64,
    /// The methods: `mcts`, `ce`, `mc`, or a comma list.
    #[arg(long, value_name = "mcts|ce|mc", default_value = "mcts,ce,mc")]
    pub method: String,
    /// Master seed (the simulator's per-encounter draws, as `casx simulate --seed`, and the
    /// searches' streams).
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// The output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// How many of each method's most likely failures per encounter keep their disturbances
    /// (and go into failures.casxe).
    #[arg(long, value_name = "K", default_value_t = 10)]
    pub keep: usize,
    /// The search settings as JSON (`casx_stress::SearchSettings`: reward, mcts, ce, model;
    /// `budget`, `seed` and `keep_sequences` come from the flags); default: the documented ones.
    #[arg(long, value_name = "FILE.json")]
    pub settings: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
}

/// The progress bar over the encounters, the reused ones counted as done.
struct Bar(indicatif::ProgressBar);

impl StressObserver for Bar {
    fn encounter_done(&self, _result: &EncounterResult, _done: u64, _total: u64) {
        self.0.inc(1);
    }

    fn resumed(&self, reused: u64, total: u64) {
        self.0.set_length(total);
        self.0.set_position(reused);
    }
}

/// Run `casx stress`.
pub fn run(args: StressArgs) -> anyhow::Result<()> {
    // Everything is checked before any search.
    let (own, intruder) = args.flight.logics()?;
    if !own.any() {
        bail!(
            "--own {}: a search needs at least one ownship logic",
            args.flight.own
        );
    }
    let methods =
        Method::parse_list(&args.method).with_context(|| format!("--method `{}`", args.method))?;
    if args.threads == Some(0) {
        bail!("--threads must be at least 1");
    }
    if args.keep == 0 {
        bail!("--keep must be at least 1 (the most likely failure is traced and exported)");
    }
    let base = match &args.settings {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading --settings {}", path.display()))?;
            serde_json::from_str::<SearchSettings>(&text).with_context(|| {
                format!(
                    "--settings {}: expected casx_stress::SearchSettings as JSON",
                    path.display()
                )
            })?
        }
        None => SearchSettings::default(),
    };
    let settings = SearchSettings {
        budget: args.budget,
        seed: args.seed,
        keep_sequences: args.keep,
        ..base
    };
    settings.validate().context("--budget")?;
    let config = args.flight.config(None)?;
    let reader = SetReader::open(&args.encounters)
        .with_context(|| format!("opening encounter set {}", args.encounters.display()))?;
    check_searchable_set(&reader, &args.encounters)?;
    let indices = select_indices(&args.index, reader.header().count)
        .map_err(|e| anyhow::anyhow!("--index {e}"))?;
    let tables = args
        .flight
        .tables((own, intruder), Some(&args.tables), &[])?;

    let bar = crate::progress::bar(indices.len() as u64, "stress");
    let run = StressRun {
        encounters_file: &args.encounters,
        index: &args.index,
        indices: &indices,
        own,
        intruder,
        tables: &tables,
        config: &config,
        settings: &settings,
        methods: &methods,
        out: &args.out,
    };
    let work = || casx_stress::run::run(&run, reader, &Bar(bar.clone()));
    let outcome = match args.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()?
            .install(work)?,
        None => work()?,
    };
    bar.finish_and_clear();
    for m in &methods {
        let rows = outcome
            .results
            .iter()
            .flat_map(|r| r.methods.iter().filter(|x| x.method == *m));
        let (mut with, mut failures) = (0, 0);
        for x in rows {
            with += usize::from(x.failures > 0);
            failures += x.failures;
        }
        crate::outln!(
            "{:<4} {} of {} encounters with a failure, {failures} failures in {} simulations each",
            m.name(),
            with,
            outcome.results.len(),
            settings.budget
        )?;
    }
    if outcome.reused > 0 {
        crate::outln!(
            "reused {} finished encounters from {}",
            outcome.reused,
            args.out.display()
        )?;
    }
    crate::outln!("wrote {}", args.out.display())?;
    Ok(())
}
