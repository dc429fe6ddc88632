//! One `casx stress` run over a set file: the selected encounters searched (those with finished
//! results of the same run on disk reused, the others written as each finishes), then the run's
//! outputs and the most likely failure's trace, figure and page.

use crate::output::{MostLikely, RunDescription, trace_most_likely, write_failures};
use crate::resume::{reuse, run_fingerprint, write_encounter};
use crate::{EncounterResult, Method, SearchSettings, StressError, StressObserver};
use casx_encounters::{Encounter, SetReader};
use casx_sim::{Equipage, LogicSelection, SimConfig, TableLogic};
use casx_study::{FlownEncounter, TraceWindow, draw_encounter};
use casx_sweep::simulation::{logic_set, table_names};
use std::path::Path;
use std::sync::Mutex;

/// What a run searches and where it writes.
#[derive(Debug, Clone, Copy)]
pub struct StressRun<'a> {
    /// The encounter-set file.
    pub encounters_file: &'a Path,
    /// The index selection, as given (for the summary).
    pub index: &'a str,
    /// The selected indices ([`crate::resume::select_indices`]), sorted.
    pub indices: &'a [u64],
    /// The ownship's logics.
    pub own: LogicSelection,
    /// The intruder's logics (none: unequipped).
    pub intruder: LogicSelection,
    /// The loaded tables by dimension slot (at least those of both aircraft's logics).
    pub tables: &'a [Option<TableLogic>; 3],
    /// The simulation settings.
    pub config: &'a SimConfig,
    /// The search settings.
    pub settings: &'a SearchSettings,
    /// The methods, in the order of the reports.
    pub methods: &'a [Method],
    /// The output directory (created if missing).
    pub out: &'a Path,
}

/// What a run found.
#[derive(Debug, Clone)]
pub struct RunOutcome {
    /// One result per selected encounter, in index order.
    pub results: Vec<EncounterResult>,
    /// How many of them were reused from the output directory.
    pub reused: usize,
}

/// Refuses a failure set (its encounters carry their disturbance sequences) for a search.
///
/// # Errors
/// [`StressError::FailureSet`].
pub fn check_searchable_set(reader: &SetReader, file: &Path) -> Result<(), StressError> {
    if reader.carries_disturbances() {
        return Err(StressError::FailureSet {
            file: file.to_path_buf(),
        });
    }
    Ok(())
}

/// Writes each finished encounter's results (the first error is kept for the end of the run)
/// and passes the report on.
struct ResultWriter<'a> {
    dir: &'a Path,
    fingerprint: &'a str,
    observer: &'a dyn StressObserver,
    failed: Mutex<Option<StressError>>,
}

impl StressObserver for ResultWriter<'_> {
    fn encounter_done(&self, result: &EncounterResult, done: u64, total: u64) {
        if let Err(e) = write_encounter(self.dir, self.fingerprint, result) {
            self.failed.lock().expect("lock").get_or_insert(e);
        }
        self.observer.encounter_done(result, done, total);
    }
}

/// Runs `run` over the encounters of `reader` (checked by [`check_searchable_set`]): reads the selected
/// encounters, reuses finished results, searches the others in the caller's rayon pool, and
/// writes `failures.csv`, `failures.casxe`, `summary.json` and the most likely failure's
/// `most_likely_trace.csv`, `most_likely.svg` and `most_likely.html`. `observer` hears how many
/// encounters were reused, then each searched encounter as it finishes.
///
/// # Errors
/// An encounter without per-second commands ([`StressError::NoCommands`]), a table missing for
/// a selected logic, a search, simulator, figure or output error.
pub fn run(
    run: &StressRun<'_>,
    reader: SetReader,
    observer: &dyn StressObserver,
) -> Result<RunOutcome, StressError> {
    let header = reader.header().clone();
    let own_set = logic_set(run.tables, run.own)?;
    let int_set = logic_set(run.tables, run.intruder)?;
    let equipage = Equipage {
        own: &own_set,
        intruder: &int_set,
    };
    let last = run.indices.last().copied().unwrap_or(0);
    let encounters: Vec<(u64, Encounter)> = reader
        .enumerate()
        .take(last as usize + 1)
        .filter(|(i, _)| run.indices.binary_search(&(*i as u64)).is_ok())
        .map(|(i, e)| Ok((i as u64, e?)))
        .collect::<Result<_, StressError>>()?;
    if let Some((index, _)) = encounters
        .iter()
        .find(|(_, e)| e.own.commands.is_empty() || e.intruder.commands.is_empty())
    {
        return Err(StressError::NoCommands {
            file: run.encounters_file.to_path_buf(),
            index: *index,
        });
    }
    let dir = run.out.join("encounters");
    std::fs::create_dir_all(&dir).map_err(|source| StressError::CreateDir {
        path: run.out.to_path_buf(),
        source,
    })?;

    let fingerprint = run_fingerprint(
        &header,
        run.own,
        run.intruder,
        &table_names(run.tables),
        run.config,
        run.settings,
        run.methods,
    )?;
    let mut results: Vec<Option<EncounterResult>> = encounters
        .iter()
        .map(|(i, _)| reuse(run.out, *i, &fingerprint, run.methods))
        .collect();
    let todo: Vec<(u64, Encounter)> = encounters
        .iter()
        .zip(&results)
        .filter(|(_, r)| r.is_none())
        .map(|(e, _)| e.clone())
        .collect();
    let reused = encounters.len() - todo.len();
    observer.resumed(reused as u64, encounters.len() as u64);
    let writer = ResultWriter {
        dir: run.out,
        fingerprint: &fingerprint,
        observer,
        failed: Mutex::new(None),
    };
    let fresh = crate::search(
        &todo,
        equipage,
        run.config,
        run.methods,
        run.settings,
        &writer,
    )?;
    if let Some(e) = writer.failed.into_inner().expect("lock") {
        return Err(e);
    }
    let mut fresh = fresh.into_iter();
    for r in results.iter_mut().filter(|r| r.is_none()) {
        *r = fresh.next();
    }
    let results: Vec<EncounterResult> = results
        .into_iter()
        .map(|r| r.expect("every encounter"))
        .collect();

    let description = RunDescription {
        encounters_file: run.encounters_file,
        index: run.index,
        own: run.own,
        intruder: run.intruder,
    };
    let most_likely = write_failures(
        run.out,
        &header,
        &encounters,
        &results,
        run.settings,
        &description,
    )?;
    // The most likely failure: its trace and page (none when nothing failed).
    if let Some(most_likely) = most_likely {
        draw_most_likely(run, &most_likely, equipage)?;
    }
    Ok(RunOutcome { results, reused })
}

/// The most likely failure's trace CSV ([`trace_most_likely`]) and its figure and page
/// (`most_likely.svg`, `most_likely.html`, drawn as `casx trace` draws an encounter).
fn draw_most_likely(
    run: &StressRun<'_>,
    most_likely: &MostLikely<'_>,
    equipage: Equipage<'_, &TableLogic>,
) -> Result<(), StressError> {
    let (flown, steps) = trace_most_likely(run.out, most_likely, equipage, run.config)?;
    let set_name = run.encounters_file.file_name().map_or_else(
        || run.encounters_file.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let drawing = draw_encounter(
        &FlownEncounter {
            encounter: most_likely.encounter,
            index: most_likely.index,
            set: &set_name,
            own: (run.own, equipage.own),
            intruder: (run.intruder, equipage.intruder),
            config: run.config,
            seed: run.settings.seed,
        },
        &steps,
        &flown,
        TraceWindow::Auto,
    )
    .map_err(|e| StressError::Figure(Box::new(e)))?;
    crate::output::write_file(&run.out.join("most_likely.svg"), drawing.svg.as_bytes())?;
    crate::output::write_file(&run.out.join("most_likely.html"), drawing.html.as_bytes())?;
    Ok(())
}
