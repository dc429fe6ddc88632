//! `casx stress`: search encounters for their most likely NMACs (`casx_stress`: MCTS, the
//! cross-entropy method, Monte Carlo) and write the failures (`failures.csv`, `summary.json`,
//! `failures.casxe` that `casx simulate` replays), and the most likely failure's trace and page.
//! Each encounter's results are written as it finishes (`encounters/<index>.json`, with the
//! run's fingerprint); a rerun reuses those that parse and match, and redoes the others.

use anyhow::{Context, bail};
use casx_encounters::{Encounter, SetHeader, SetReader, SetWriter};
use casx_metrics::report::encounter_page;
use casx_sim::{Equipage, LogicSelection, LogicSet, SimConfig, TableLogic, load_tables};
use casx_stress::{EncounterResult, Method, SearchSettings, StressObserver};
use clap::Args;
use std::fmt::Write as _;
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

/// The indices `--index` names: a comma list of `I` and `I..J` (from I to J - 1), sorted.
fn parse_indices(text: &str, count: u64, file: &Path) -> anyhow::Result<Vec<u64>> {
    let bad = || {
        anyhow::anyhow!(
            "--index `{text}`: expected I, I..J (I < J) or a comma list of them, with non-negative integers"
        )
    };
    let mut out = Vec::new();
    for part in text.split(',') {
        let (start, end) = match part.split_once("..") {
            Some((a, b)) => (
                a.trim().parse::<u64>().map_err(|_| bad())?,
                b.trim().parse::<u64>().map_err(|_| bad())?,
            ),
            None => {
                let i = part.trim().parse::<u64>().map_err(|_| bad())?;
                (i, i.saturating_add(1))
            }
        };
        if start >= end {
            return Err(bad());
        }
        if end > count {
            bail!(
                "--index {text}: {} is not in {} (it has {count} encounters, indices 0..{count})",
                end - 1,
                file.display()
            );
        }
        out.extend(start..end);
    }
    out.sort_unstable();
    out.dedup();
    Ok(out)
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

/// One encounter's results on disk, with what they were computed from.
#[derive(serde::Serialize, serde::Deserialize)]
struct EncounterFile {
    fingerprint: String,
    result: EncounterResult,
}

fn encounter_path(dir: &Path, index: u64) -> PathBuf {
    dir.join("encounters").join(format!("{index}.json"))
}

/// Every float of `value` as its bit pattern (`"f64:<hex>"`): serde_json's parser does not
/// round-trip every float exactly, and a reused result must be the bits that were computed.
fn floats_to_bits(value: &mut serde_json::Value) {
    use serde_json::Value;
    match value {
        Value::Number(n) if n.is_f64() => {
            let bits = n.as_f64().expect("an f64").to_bits();
            *value = Value::String(format!("f64:{bits:016x}"));
        }
        Value::Array(items) => items.iter_mut().for_each(floats_to_bits),
        Value::Object(map) => map.values_mut().for_each(floats_to_bits),
        _ => {}
    }
}

/// The inverse of [`floats_to_bits`] (`None` for a malformed pattern).
fn bits_to_floats(value: &mut serde_json::Value) -> Option<()> {
    use serde_json::Value;
    match value {
        Value::String(s) if s.starts_with("f64:") => {
            let bits = u64::from_str_radix(&s[4..], 16).ok()?;
            *value = Value::Number(serde_json::Number::from_f64(f64::from_bits(bits))?);
        }
        Value::Array(items) => items.iter_mut().try_for_each(bits_to_floats)?,
        Value::Object(map) => map.values_mut().try_for_each(bits_to_floats)?,
        _ => {}
    }
    Some(())
}

/// A finished encounter's file, if it parses and was computed for this run.
fn reuse(dir: &Path, index: u64, fingerprint: &str, methods: &[Method]) -> Option<EncounterResult> {
    let bytes = std::fs::read(encounter_path(dir, index)).ok()?;
    let mut value: serde_json::Value = serde_json::from_slice(&bytes).ok()?;
    bits_to_floats(&mut value)?;
    let file: EncounterFile = serde_json::from_value(value).ok()?;
    let ok = file.fingerprint == fingerprint
        && file.result.index == index
        && file
            .result
            .methods
            .iter()
            .map(|m| m.method)
            .eq(methods.iter().copied());
    ok.then_some(file.result)
}

struct Writer<'a> {
    dir: &'a Path,
    fingerprint: &'a str,
    bar: indicatif::ProgressBar,
    failed: std::sync::Mutex<Option<anyhow::Error>>,
}

impl StressObserver for Writer<'_> {
    fn encounter_done(&self, result: &EncounterResult, _done: u64, _total: u64) {
        let file = EncounterFile {
            fingerprint: self.fingerprint.to_string(),
            result: result.clone(),
        };
        let written = serde_json::to_value(&file)
            .and_then(|mut value| {
                floats_to_bits(&mut value);
                serde_json::to_vec(&value)
            })
            .map_err(anyhow::Error::from)
            .and_then(|json| write_atomically(&encounter_path(self.dir, result.index), &json));
        if let Err(e) = written {
            self.failed.lock().expect("lock").get_or_insert(e);
        }
        self.bar.inc(1);
    }
}

#[derive(serde::Serialize)]
struct SummaryRow {
    encounter: u64,
    id: u64,
    method: Method,
    simulations: u64,
    failures: u64,
    failure_rate: f64,
    first_failure_index: Option<u64>,
    best_log_likelihood: Option<f64>,
    min_miss_distance: f64,
}

#[derive(serde::Serialize)]
struct MethodTotals {
    method: Method,
    encounters: usize,
    encounters_with_failures: usize,
    failures: u64,
    simulations: u64,
}

#[derive(serde::Serialize)]
struct Summary {
    encounters_file: String,
    index: String,
    own: String,
    intruder: String,
    seed: u64,
    budget: u64,
    settings: SearchSettings,
    totals: Vec<MethodTotals>,
    results: Vec<SummaryRow>,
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
    let fingerprint = serde_json::to_string(&(
        &header,
        own_sel.to_string(),
        int_sel.to_string(),
        &table_names,
        format!("{config:?}"),
        &settings,
        methods.iter().map(|m| m.name()).collect::<Vec<_>>(),
        env!("CARGO_PKG_VERSION"),
    ))?;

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

    write_outputs(
        &args,
        &header,
        &encounters,
        &results,
        equipage,
        &config,
        &settings,
        own_sel,
        int_sel,
    )?;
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

fn advisories_text(f: &casx_stress::Failure) -> String {
    f.advisories
        .iter()
        .map(|a| format!("{}:{}:{}", a.t_s, a.dimension, a.advisory))
        .collect::<Vec<_>>()
        .join(" ")
}

#[allow(clippy::too_many_arguments)]
fn write_outputs(
    args: &StressArgs,
    header: &SetHeader,
    encounters: &[(u64, Encounter)],
    results: &[EncounterResult],
    equipage: Equipage<'_, &TableLogic>,
    config: &SimConfig,
    settings: &SearchSettings,
    own_sel: LogicSelection,
    int_sel: LogicSelection,
) -> anyhow::Result<()> {
    // failures.csv and failures.casxe: every failure; the kept ones into the set, in order.
    let mut csv = String::from(
        "encounter,id,method,rank,iteration,log_likelihood,nmac_s,hmd_ft,vmd_ft,replay_index,advisories\n",
    );
    let mut exported: Vec<(&Encounter, casx_encounters::CarriedDisturbance)> = Vec::new();
    let mut best: Option<(f64, usize)> = None;
    for (r, (_, encounter)) in results.iter().zip(encounters) {
        for m in &r.methods {
            for (rank, f) in m.found.iter().enumerate() {
                let replay = f.carried(settings.seed, &settings.model).map(|c| {
                    exported.push((encounter, c));
                    exported.len() - 1
                });
                if let Some(at) = replay
                    && best.is_none_or(|(ll, _)| f.log_likelihood > ll)
                {
                    best = Some((f.log_likelihood, at));
                }
                writeln!(
                    csv,
                    "{},{},{},{},{},{},{},{},{},{},{}",
                    r.index,
                    r.id,
                    m.method,
                    rank + 1,
                    f.iteration,
                    f.log_likelihood,
                    f.nmac_s,
                    f.hmd_ft,
                    f.vmd_ft,
                    replay.map_or(String::new(), |i| i.to_string()),
                    advisories_text(f)
                )?;
            }
        }
    }
    write_atomically(&args.out.join("failures.csv"), csv.as_bytes())?;
    let set_path = args.out.join("failures.casxe");
    let mut set_header = header.clone();
    set_header.first_index = 0;
    set_header.count = exported.len() as u64;
    set_header.generator = concat!("casx stress ", env!("CARGO_PKG_VERSION")).to_string();
    let mut set = SetWriter::create_carrying(&set_path, &set_header)?;
    for (e, c) in &exported {
        set.write_carrying(e, Some(c))?;
    }
    set.finish()?;

    let rows: Vec<SummaryRow> = results
        .iter()
        .flat_map(|r| {
            r.methods.iter().map(|m| SummaryRow {
                encounter: r.index,
                id: r.id,
                method: m.method,
                simulations: m.simulations,
                failures: m.failures,
                failure_rate: m.failure_rate,
                first_failure_index: m.first_failure_index,
                best_log_likelihood: m.best_log_likelihood,
                min_miss_distance: m.min_miss_distance,
            })
        })
        .collect();
    let methods: Vec<Method> = results
        .first()
        .map(|r| r.methods.iter().map(|m| m.method).collect())
        .unwrap_or_default();
    let totals = methods
        .iter()
        .map(|&method| {
            let of: Vec<&SummaryRow> = rows.iter().filter(|r| r.method == method).collect();
            MethodTotals {
                method,
                encounters: of.len(),
                encounters_with_failures: of.iter().filter(|r| r.failures > 0).count(),
                failures: of.iter().map(|r| r.failures).sum(),
                simulations: of.iter().map(|r| r.simulations).sum(),
            }
        })
        .collect();
    let summary = Summary {
        encounters_file: args.encounters.display().to_string(),
        index: args.index.clone(),
        own: own_sel.to_string(),
        intruder: if int_sel.any() {
            int_sel.to_string()
        } else {
            "unequipped".into()
        },
        seed: settings.seed,
        budget: settings.budget,
        settings: *settings,
        totals,
        results: rows,
    };
    let json = serde_json::to_string_pretty(&summary)?;
    write_atomically(
        &args.out.join("summary.json"),
        format!("{json}\n").as_bytes(),
    )?;

    // The most likely failure: its trace and page (none when nothing failed).
    if let Some((_, at)) = best {
        let (encounter, carried) = &exported[at];
        let index = encounters
            .iter()
            .find(|(_, e)| std::ptr::eq(e, *encounter))
            .map_or(0, |(i, _)| *i);
        let (run, steps) =
            casx_sim::simulate_carried_traced(encounter, index, equipage, config, carried)?;
        write_trace_csv(&args.out.join("most_likely_trace.csv"), index, &steps)?;
        let set_name = args.encounters.file_name().map_or_else(
            || args.encounters.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let mut trace = casx_study::encounter_trace(
            &casx_study::FlownEncounter {
                encounter,
                index,
                set: &set_name,
                own: (own_sel, equipage.own),
                intruder: (int_sel, equipage.intruder),
                config,
                seed: settings.seed,
            },
            &steps,
            &run,
        );
        trace.window_s = Some(trace.auto_window());
        let (svg, html) = encounter_page(&trace).context("drawing the most likely failure")?;
        write_atomically(&args.out.join("most_likely.svg"), svg.markup.as_bytes())?;
        write_atomically(&args.out.join("most_likely.html"), html.as_bytes())?;
    }
    Ok(())
}

fn write_trace_csv(path: &Path, index: u64, steps: &[casx_sim::TraceStep]) -> anyhow::Result<()> {
    let mut text = String::from(
        "index,t_s,own_x_ft,own_y_ft,own_h_ft,own_speed_fps,own_heading_deg,own_vertical_rate_fps,\
int_x_ft,int_y_ft,int_h_ft,int_speed_fps,int_heading_deg,int_vertical_rate_fps,hsep_ft,vsep_ft,\
own_speed_adv,own_horizontal_adv,own_vertical_adv,int_speed_adv,int_horizontal_adv,int_vertical_adv\n",
    );
    let adv = |a: &Option<String>| a.clone().unwrap_or_default();
    for s in steps {
        let (o, i) = (&s.own, &s.intruder);
        writeln!(
            text,
            "{index},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            s.t_s,
            o.x_ft,
            o.y_ft,
            o.h_ft,
            o.ground_speed_fps,
            o.heading_rad.to_degrees(),
            o.vertical_rate_fps,
            i.x_ft,
            i.y_ft,
            i.h_ft,
            i.ground_speed_fps,
            i.heading_rad.to_degrees(),
            i.vertical_rate_fps,
            (i.x_ft - o.x_ft).hypot(i.y_ft - o.y_ft),
            (i.h_ft - o.h_ft).abs(),
            adv(&s.own_advisories[0]),
            adv(&s.own_advisories[1]),
            adv(&s.own_advisories[2]),
            adv(&s.intruder_advisories[0]),
            adv(&s.intruder_advisories[1]),
            adv(&s.intruder_advisories[2]),
        )?;
    }
    write_atomically(path, text.as_bytes())
}
