//! `casx stress`: search encounters for their most likely NMACs (`casx_stress`: MCTS, the
//! cross-entropy method, Monte Carlo) and write the failures (`failures.csv`, `summary.json`,
//! `failures.casxe` that `casx simulate` replays), and the most likely failure's trace and page.
//! Each encounter's results are written as it finishes (`encounters/<index>.json`, with the
//! run's fingerprint); a rerun reuses those that parse and match, and redoes the others.

use anyhow::{Context, bail};
use casx_encounters::{Encounter, SetReader};
use casx_metrics::report::encounter_page;
use casx_sim::{Equipage, LogicSelection, LogicSet, SimConfig, TableLogic, load_tables};
use casx_stress::output::{MostLikely, RunDescription, trace_most_likely, write_failures};
use casx_stress::resume::{reuse, run_fingerprint, select_indices, write_encounter};
use casx_stress::{EncounterResult, Method, SearchSettings, StressError, StressObserver};
use clap::Args;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::simulate::{AltimetryArg, flight_config, parse_intruder, write_atomically};

/// Arguments of `casx stress`.
#[derive(Debug, Args)]
pub struct StressArgs {
    /// The encounter-set file (`.casxe`).
    #[arg(long, value_name = "FILE")]
    pub encounters: PathBuf,
    /// The encounters searched: an index `I`, `I..J` (from I to J - 1), or a comma list of them.
    #[arg(long, value_name = "I[..J][,...]")]
    pub index: String,
    /// The ownship's logics: letters S, H, V joined by `+`.
    #[arg(long, value_name = "LOGICS")]
    pub own: String,
    /// The intruder: `unequipped`, or its logics.
    #[arg(long, value_name = "unequipped|LOGICS", default_value = "unequipped")]
    pub intruder: String,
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
    /// Belief samples per QMDP query.
    #[arg(long, value_name = "K", default_value_t = 5)]
    pub belief_samples: usize,
    /// Altimetry error: `analytic`, `sampled`, `none` (as for `casx simulate`).
    #[arg(long, value_enum, default_value_t = AltimetryArg::Analytic)]
    pub altimetry: AltimetryArg,
    /// The pilot's response delays: `FIRST,SUBSEQUENT` in seconds, or `markov`.
    #[arg(long, value_name = "FIRST,SUBSEQUENT|markov", default_value = "5,3")]
    pub pilot_delay: String,
}

/// The indices `--index` names ([`casx_stress::resume::select_indices`]), its errors naming the
/// flag and the set file.
fn parse_indices(text: &str, count: u64, file: &Path) -> anyhow::Result<Vec<u64>> {
    select_indices(text, count).map_err(|e| match e {
        StressError::IndexOutOfRange { index, count, .. } => anyhow::anyhow!(
            "--index {text}: {index} is not in {} (it has {count} encounters, indices 0..{count})",
            file.display()
        ),
        _ => anyhow::anyhow!(
            "--index `{text}`: expected I, I..J (I < J) or a comma list of them, with non-negative integers"
        ),
    })
}

fn parse_methods(text: &str) -> anyhow::Result<Vec<Method>> {
    let mut out = Vec::new();
    for part in text.split(',') {
        let m: Method = part.parse().with_context(|| format!("--method `{text}`"))?;
        if !out.contains(&m) {
            out.push(m);
        }
    }
    Ok(out)
}

struct Writer<'a> {
    dir: &'a Path,
    fingerprint: &'a str,
    bar: indicatif::ProgressBar,
    failed: std::sync::Mutex<Option<anyhow::Error>>,
}

impl StressObserver for Writer<'_> {
    fn encounter_done(&self, result: &EncounterResult, _done: u64, _total: u64) {
        if let Err(e) = write_encounter(self.dir, self.fingerprint, result) {
            self.failed.lock().expect("lock").get_or_insert(e.into());
        }
        self.bar.inc(1);
    }
}

/// Run `casx stress`.
pub fn run(args: StressArgs) -> anyhow::Result<()> {
    // Everything is checked before any search.
    let own_sel: LogicSelection = args.own.parse().context("--own")?;
    if !own_sel.any() {
        bail!(
            "--own {}: a search needs at least one ownship logic",
            args.own
        );
    }
    let int_sel = parse_intruder(&args.intruder)?;
    let methods = parse_methods(&args.method)?;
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
    let config = flight_config(
        args.belief_samples,
        args.altimetry,
        true,
        SimConfig::default().track_initiation_reports,
        &args.pilot_delay,
    )?;
    let reader = SetReader::open(&args.encounters)
        .with_context(|| format!("opening encounter set {}", args.encounters.display()))?;
    if reader.carries_disturbances() {
        bail!(
            "{}: its encounters carry fixed disturbance sequences (a `casx stress` failure set); search the set they came from",
            args.encounters.display()
        );
    }
    let header = reader.header().clone();
    let indices = parse_indices(&args.index, header.count, &args.encounters)?;
    let mut wanted = own_sel;
    for d in int_sel.dimensions() {
        wanted.active[d.slot()] = true;
    }
    let tables = load_tables(&args.tables, wanted)
        .context("--tables (solve a missing table with `casx solve`)")?;
    let pick = |sel: LogicSelection| {
        LogicSet::new(sel.dimensions().filter_map(|d| tables[d.slot()].as_ref()))
    };
    let own_set = pick(own_sel)?;
    let int_set = pick(int_sel)?;
    let last = *indices.last().expect("at least one index");
    let encounters: Vec<(u64, Encounter)> = reader
        .enumerate()
        .take(last as usize + 1)
        .filter(|(i, _)| indices.binary_search(&(*i as u64)).is_ok())
        .map(|(i, e)| Ok((i as u64, e?)))
        .collect::<anyhow::Result<_>>()
        .with_context(|| format!("reading {}", args.encounters.display()))?;
    for (index, e) in &encounters {
        if e.own.commands.is_empty() || e.intruder.commands.is_empty() {
            bail!(
                "{} encounter {index}: a track has no per-second commands; the likelihood of the command perturbations needs one per second",
                args.encounters.display()
            );
        }
    }
    std::fs::create_dir_all(args.out.join("encounters"))
        .with_context(|| format!("creating {}", args.out.display()))?;

    let table_names: Vec<String> = casx_sim::Dimension::ALL
        .iter()
        .filter_map(|d| {
            tables[d.slot()]
                .as_ref()
                .map(|t| format!("{}: {}", d.name(), t.inner().config().name()))
        })
        .collect();
    let fingerprint = run_fingerprint(
        &header,
        own_sel,
        int_sel,
        &table_names,
        &config,
        &settings,
        &methods,
    )?;

    let mut results: Vec<Option<EncounterResult>> = encounters
        .iter()
        .map(|(i, _)| reuse(&args.out, *i, &fingerprint, &methods))
        .collect();
    let todo: Vec<(u64, Encounter)> = encounters
        .iter()
        .zip(&results)
        .filter(|(_, r)| r.is_none())
        .map(|(e, _)| e.clone())
        .collect();
    let equipage = Equipage {
        own: &own_set,
        intruder: &int_set,
    };
    let bar = crate::progress::bar(encounters.len() as u64, "stress");
    bar.set_position((encounters.len() - todo.len()) as u64);
    let writer = Writer {
        dir: &args.out,
        fingerprint: &fingerprint,
        bar: bar.clone(),
        failed: std::sync::Mutex::new(None),
    };
    let work = || casx_stress::search(&todo, equipage, &config, &methods, &settings, &writer);
    let fresh = match args.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()?
            .install(work)?,
        None => work()?,
    };
    bar.finish_and_clear();
    if let Some(e) = writer.failed.lock().expect("lock").take() {
        return Err(e.context("writing an encounter's results"));
    }
    let reused = encounters.len() - todo.len();
    let mut fresh = fresh.into_iter();
    for r in results.iter_mut().filter(|r| r.is_none()) {
        *r = fresh.next();
    }
    let results: Vec<EncounterResult> = results
        .into_iter()
        .map(|r| r.expect("every encounter"))
        .collect();

    let run = RunDescription {
        encounters_file: &args.encounters,
        index: &args.index,
        own: own_sel,
        intruder: int_sel,
    };
    let most_likely = write_failures(&args.out, &header, &encounters, &results, &settings, &run)?;
    // The most likely failure: its trace and page (none when nothing failed).
    if let Some(most_likely) = most_likely {
        draw_most_likely(&args, &most_likely, equipage, &config, &settings, run)?;
    }
    let mut out = std::io::stdout().lock();
    for m in &methods {
        let rows = results
            .iter()
            .flat_map(|r| r.methods.iter().filter(|x| x.method == *m));
        let (mut with, mut failures) = (0, 0);
        for x in rows {
            with += usize::from(x.failures > 0);
            failures += x.failures;
        }
        writeln!(
            out,
            "{:<4} {} of {} encounters with a failure, {failures} failures in {} simulations each",
            m.name(),
            with,
            results.len(),
            settings.budget
        )?;
    }
    if reused > 0 {
        writeln!(
            out,
            "reused {reused} finished encounters from {}",
            args.out.display()
        )?;
    }
    writeln!(out, "wrote {}", args.out.display())?;
    Ok(())
}

/// The most likely failure's trace CSV ([`casx_stress::output::trace_most_likely`]) and its
/// figure and page (`most_likely.svg`, `most_likely.html`, drawn by the study's trace figure).
fn draw_most_likely(
    args: &StressArgs,
    most_likely: &MostLikely<'_>,
    equipage: Equipage<'_, &TableLogic>,
    config: &SimConfig,
    settings: &SearchSettings,
    run: RunDescription<'_>,
) -> anyhow::Result<()> {
    let (flown, steps) = trace_most_likely(&args.out, most_likely, equipage, config)?;
    let set_name = args.encounters.file_name().map_or_else(
        || args.encounters.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let mut trace = casx_study::encounter_trace(
        &casx_study::FlownEncounter {
            encounter: most_likely.encounter,
            index: most_likely.index,
            set: &set_name,
            own: (run.own, equipage.own),
            intruder: (run.intruder, equipage.intruder),
            config,
            seed: settings.seed,
        },
        &steps,
        &flown,
    );
    trace.window_s = Some(trace.auto_window());
    let (svg, html) = encounter_page(&trace).context("drawing the most likely failure")?;
    write_atomically(&args.out.join("most_likely.svg"), svg.markup.as_bytes())?;
    write_atomically(&args.out.join("most_likely.html"), html.as_bytes())?;
    Ok(())
}
