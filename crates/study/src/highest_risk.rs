//! The highest-risk encounter of each logic set on the risk-ratio set (equipped against
//! unequipped): picked from the run's records, flown again with its trace and drawn as
//! `figures/encounter-<set>-eu-<logics>.svg` (+ `.html`), the report's links.

use std::path::Path;

use casx_encounters::SetReader;
use casx_metrics::report::encounter_page;
use casx_sim::altimetry::{NMAC_HORIZONTAL_FT, NMAC_VERTICAL_FT};
use casx_sim::{EncounterRecord, Equipage, LogicSet};

use super::{Layout, RunRecords, StudyPlan, Tables, run_tag, sim_config, write_atomic};
use crate::FlownEncounter;
use crate::error::{Context, bail};
use crate::spec::Role;

/// Why an encounter was picked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Basis {
    /// The largest weighted NMAC contribution, weight x P(NMAC).
    NmacContribution,
    /// No encounter has P(NMAC) > 0: the smallest miss distance ([`miss_ratio`]).
    SmallestMiss,
}

/// How far an encounter's miss at TCA is from the NMAC cylinder: the larger of HMD / 500 ft and
/// VMD / 100 ft (below 1: inside it).
pub fn miss_ratio(record: &EncounterRecord) -> f64 {
    (record.hmd_ft / NMAC_HORIZONTAL_FT).max(record.vmd_ft / NMAC_VERTICAL_FT)
}

/// The position in `records` of the highest-risk encounter and why: the largest weight x
/// P(NMAC), or (none above 0) the smallest [`miss_ratio`]; ties go to the lowest encounter index.
pub fn select(records: &[EncounterRecord]) -> Option<(usize, Basis)> {
    let contribution = |r: &EncounterRecord| r.weight * r.p_nmac;
    let by_index = |a: &EncounterRecord, b: &EncounterRecord| b.index.cmp(&a.index);
    let best = records
        .iter()
        .enumerate()
        .filter(|(_, r)| contribution(r) > 0.0)
        .max_by(|(_, a), (_, b)| {
            contribution(a)
                .total_cmp(&contribution(b))
                .then_with(|| by_index(a, b))
        });
    if let Some((i, _)) = best {
        return Some((i, Basis::NmacContribution));
    }
    records
        .iter()
        .enumerate()
        .min_by(|(_, a), (_, b)| {
            miss_ratio(a)
                .total_cmp(&miss_ratio(b))
                .then_with(|| a.index.cmp(&b.index))
        })
        .map(|(i, _)| (i, Basis::SmallestMiss))
}

/// One logic set's highest-risk encounter, flown and drawn.
#[derive(Debug, Clone)]
pub struct HighestRisk {
    /// The set flown (the risk-ratio set).
    pub set: String,
    /// The logic combination (`S+V+H`).
    pub logics: String,
    /// Its record in the run file (equal to the re-flown one).
    pub record: EncounterRecord,
    /// Why it was picked.
    pub basis: Basis,
    /// The figure's file stem under `figures/` (`encounter-llcem-eu-svh`).
    pub stem: String,
}

/// Picks, re-flies and draws the highest-risk encounter of every logic set flown equipped
/// against unequipped on the risk-ratio set; none when the spec has no such set or runs.
pub(crate) fn highest_risk_encounters(
    layout: &Layout,
    plan: &StudyPlan,
    runs: &RunRecords,
    tables: &Tables,
    set_path: impl Fn(&str) -> Option<std::path::PathBuf>,
) -> crate::Result<Vec<HighestRisk>> {
    let spec = &plan.spec;
    let Some(set) = spec.set_for(Role::RiskRatio) else {
        return Ok(Vec::new());
    };
    if !spec.equipages.iter().any(|e| e == "eu") {
        return Ok(Vec::new());
    }
    let Some(path) = set_path(&set.name) else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for logics in spec.combinations.iter().filter(|l| *l != "none") {
        let Some(records) = runs.get(&set.name, "eu", logics) else {
            continue;
        };
        let Some((i, basis)) = select(records) else {
            continue;
        };
        let record = records[i];
        let stem = format!("encounter-{}-eu-{}", set.name, run_tag(logics));
        fly_and_draw(
            layout, plan, tables, &path, &set.name, logics, &record, &stem,
        )
        .with_context(|| format!("drawing figures/{stem}.svg"))?;
        out.push(HighestRisk {
            set: set.name.clone(),
            logics: logics.clone(),
            record,
            basis,
            stem,
        });
    }
    Ok(out)
}

/// Flies one encounter again as its run did (same settings, seed and index), checks the flight
/// is the recorded one, and writes its figure and page.
#[allow(clippy::too_many_arguments)]
fn fly_and_draw(
    layout: &Layout,
    plan: &StudyPlan,
    tables: &Tables,
    set_path: &Path,
    set: &str,
    logics: &str,
    record: &EncounterRecord,
    stem: &str,
) -> crate::Result<()> {
    let encounter = SetReader::open(set_path)?
        .nth(record.index as usize)
        .with_context(|| {
            format!(
                "the set {} ended before index {}",
                set_path.display(),
                record.index
            )
        })??;
    let own = tables.logic_set(logics)?;
    let intruder = LogicSet::default();
    let config = sim_config(plan);
    let mut steps = Vec::new();
    let run = casx_sim::simulate_encounter_traced(
        &encounter,
        record.index,
        Equipage {
            own: &own,
            intruder: &intruder,
        },
        &config,
        plan.spec.seed,
        Some(&mut steps),
    )?;
    if run.record.hmd_ft.to_bits() != record.hmd_ft.to_bits()
        || run.record.vmd_ft.to_bits() != record.vmd_ft.to_bits()
    {
        bail!(
            "encounter {} of set {set} flown again with {logics} misses by HMD {} ft, VMD {} ft, \
             but its run record says HMD {} ft, VMD {} ft",
            record.index,
            run.record.hmd_ft,
            run.record.vmd_ft,
            record.hmd_ft,
            record.vmd_ft
        );
    }
    let mut trace = crate::encounter_trace(
        &FlownEncounter {
            encounter: &encounter,
            index: record.index,
            set,
            own: (own.selection(), &own),
            intruder: (intruder.selection(), &intruder),
            config: &config,
            seed: plan.spec.seed,
        },
        &steps,
        &run,
    );
    trace.window_s = Some(trace.auto_window());
    let (svg, html) = encounter_page(&trace)?;
    write_atomic(
        &layout.file(&format!("figures/{stem}.svg")),
        svg.markup.as_bytes(),
    )?;
    write_atomic(
        &layout.file(&format!("figures/{stem}.html")),
        html.as_bytes(),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(index: u64, weight: f64, p_nmac: f64, hmd_ft: f64, vmd_ft: f64) -> EncounterRecord {
        // Every field zero (false for the flags), from the run file's field names.
        let fields: serde_json::Map<String, serde_json::Value> = casx_sim::CSV_HEADER
            .split(',')
            .map(|name| {
                let flag = ["nmac", "nmac_nominal", "alerted"].contains(&name)
                    || name.ends_with("_alerted");
                (
                    name.to_string(),
                    serde_json::json!(if flag {
                        serde_json::json!(false)
                    } else {
                        serde_json::json!(0)
                    }),
                )
            })
            .collect();
        let zero: EncounterRecord = serde_json::from_value(fields.into()).unwrap();
        EncounterRecord {
            index,
            id: 1000 + index,
            weight,
            p_nmac,
            hmd_ft,
            vmd_ft,
            ..zero
        }
    }

    #[test]
    fn the_largest_weighted_nmac_contribution_is_picked() {
        // 0.5 x 0.8 = 0.4 beats 1.0 x 0.3 and a larger P(NMAC) of small weight.
        let records = [
            record(0, 1.0, 0.3, 100.0, 10.0),
            record(1, 0.5, 0.8, 900.0, 50.0),
            record(2, 0.1, 1.0, 10.0, 1.0),
            record(3, 2.0, 0.0, 0.0, 0.0),
        ];
        assert_eq!(select(&records), Some((1, Basis::NmacContribution)));
    }

    #[test]
    fn ties_go_to_the_lowest_index() {
        let records = [
            record(7, 1.0, 0.25, 0.0, 0.0),
            record(3, 0.5, 0.5, 0.0, 0.0),
            record(9, 0.25, 1.0, 0.0, 0.0),
        ];
        assert_eq!(select(&records), Some((1, Basis::NmacContribution)));
        let misses = [
            record(5, 1.0, 0.0, 1000.0, 50.0),
            record(2, 1.0, 0.0, 250.0, 200.0),
            record(4, 1.0, 0.0, 1000.0, 0.0),
        ];
        // Ratios 2, 2, 2: the lowest index (2) wins.
        assert_eq!(select(&misses), Some((1, Basis::SmallestMiss)));
    }

    #[test]
    fn without_an_nmac_the_smallest_miss_is_picked() {
        // Ratios: max(600/500, 50/100) = 1.2; max(100/500, 150/100) = 1.5; max(550/500, 20/100) = 1.1.
        let records = [
            record(0, 1.0, 0.0, 600.0, 50.0),
            record(1, 3.0, 0.0, 100.0, 150.0),
            record(2, 0.1, 0.0, 550.0, 20.0),
        ];
        assert_eq!(select(&records), Some((2, Basis::SmallestMiss)));
        assert_eq!(select(&[]), None);
    }
}
