//! CSV export and summaries (histograms) of encounter sets.

use std::io::Write;

use crate::encounter::Encounter;
use crate::error::Result;

/// Columns every per-encounter CSV starts with (then the set's variable names).
pub const ENCOUNTER_CSV_COLUMNS: [&str; 6] = [
    "id",
    "weight",
    "hmd_ft",
    "vmd_ft",
    "rel_heading_deg",
    "tca_s",
];
/// Columns of the 1 Hz tracks CSV.
pub const TRACK_CSV_COLUMNS: [&str; 9] = [
    "id",
    "aircraft",
    "t_s",
    "x_ft",
    "y_ft",
    "h_ft",
    "ground_speed_fps",
    "heading_deg",
    "vertical_rate_fps",
];

/// Writes one CSV row per encounter: [`ENCOUNTER_CSV_COLUMNS`] then `variable_names`.
#[derive(Debug)]
pub struct EncounterCsvWriter<W: Write> {
    out: csv::Writer<W>,
    variables: usize,
}

impl<W: Write> EncounterCsvWriter<W> {
    /// Writes the header row.
    pub fn new(out: W, variable_names: &[String]) -> Result<Self> {
        let mut out = csv::Writer::from_writer(out);
        let mut header: Vec<&str> = ENCOUNTER_CSV_COLUMNS.to_vec();
        header.extend(variable_names.iter().map(String::as_str));
        out.write_record(&header)?;
        Ok(Self {
            out,
            variables: variable_names.len(),
        })
    }

    /// Writes one encounter's row.
    pub fn write(&mut self, e: &Encounter) -> Result<()> {
        let mut row = Vec::with_capacity(6 + self.variables);
        row.push(e.id.to_string());
        for v in [
            e.weight,
            e.nominal.hmd_ft,
            e.nominal.vmd_ft,
            e.nominal.rel_heading_rad.to_degrees(),
            e.nominal.tca_s,
        ] {
            row.push(v.to_string());
        }
        for i in 0..self.variables {
            row.push(e.variables.get(i).map_or_else(String::new, f64::to_string));
        }
        self.out.write_record(&row)?;
        Ok(())
    }

    /// Flushes and returns the inner writer.
    pub fn finish(self) -> Result<W> {
        self.out
            .into_inner()
            .map_err(|e| crate::EncounterError::Csv(csv::Error::from(e.into_error())))
    }
}

/// Writes the 1 Hz states of both aircraft of each encounter ([`TRACK_CSV_COLUMNS`]; aircraft 1 =
/// ownship, 2 = intruder).
#[derive(Debug)]
pub struct TrackCsvWriter<W: Write> {
    out: csv::Writer<W>,
}

impl<W: Write> TrackCsvWriter<W> {
    /// Writes the header row.
    pub fn new(out: W) -> Result<Self> {
        let mut out = csv::Writer::from_writer(out);
        out.write_record(TRACK_CSV_COLUMNS)?;
        Ok(Self { out })
    }

    /// Writes one encounter's rows.
    pub fn write(&mut self, e: &Encounter) -> Result<()> {
        for (aircraft, track) in [(1, &e.own), (2, &e.intruder)] {
            for (t, s) in track.states().iter().enumerate() {
                self.out.write_record(&[
                    e.id.to_string(),
                    aircraft.to_string(),
                    t.to_string(),
                    s.x_ft.to_string(),
                    s.y_ft.to_string(),
                    s.h_ft.to_string(),
                    s.ground_speed_fps.to_string(),
                    s.heading_rad.to_degrees().to_string(),
                    s.vertical_rate_fps.to_string(),
                ])?;
            }
        }
        Ok(())
    }

    /// Flushes and returns the inner writer.
    pub fn finish(self) -> Result<W> {
        self.out
            .into_inner()
            .map_err(|e| crate::EncounterError::Csv(csv::Error::from(e.into_error())))
    }
}

/// A weighted histogram with fixed bin edges (values outside go to the first/last bin).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Histogram {
    /// Bin edges (`counts.len() + 1` values).
    pub edges: Vec<f64>,
    /// Encounters per bin.
    pub counts: Vec<u64>,
    /// Sum of weights per bin.
    pub weights: Vec<f64>,
}

impl Histogram {
    /// An empty histogram over `edges`.
    pub fn new(edges: Vec<f64>) -> Self {
        let n = edges.len().saturating_sub(1).max(1);
        Self {
            edges,
            counts: vec![0; n],
            weights: vec![0.0; n],
        }
    }

    /// Adds a value with a weight.
    pub fn add(&mut self, value: f64, weight: f64) {
        let n = self.counts.len();
        let bin = self.edges[1..]
            .iter()
            .position(|&e| value < e)
            .unwrap_or(n - 1)
            .min(n - 1);
        self.counts[bin] += 1;
        self.weights[bin] += weight;
    }
}

/// Count, weights and histograms of the nominal geometry of a set (`casx encounters info`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SetSummary {
    /// Number of encounters.
    pub count: u64,
    /// Sum of the importance weights.
    pub weight_sum: f64,
    /// Smallest weight.
    pub weight_min: f64,
    /// Largest weight.
    pub weight_max: f64,
    /// Encounters with hmd < 500 ft and vmd < 100 ft at TCA (NMAC at TCA without CAS).
    pub nmac_at_tca: u64,
    /// Weighted fraction of those (sum of their weights / weight sum).
    pub nmac_at_tca_weighted_fraction: f64,
    /// Horizontal miss distance (ft).
    pub hmd_ft: Histogram,
    /// Vertical miss distance (ft).
    pub vmd_ft: Histogram,
    /// Relative heading at TCA (deg, counter-clockwise, -180..180).
    pub rel_heading_deg: Histogram,
    /// Shortest time from the start to TCA (the lead time, s).
    pub tca_s_min: f64,
    /// Longest time from the start to TCA (s).
    pub tca_s_max: f64,
    /// Shortest flight (the shorter track of an encounter, s).
    pub duration_s_min: f64,
    /// Longest flight (s).
    pub duration_s_max: f64,
}

impl Default for SetSummary {
    fn default() -> Self {
        Self {
            count: 0,
            weight_sum: 0.0,
            weight_min: f64::INFINITY,
            weight_max: f64::NEG_INFINITY,
            nmac_at_tca: 0,
            nmac_at_tca_weighted_fraction: 0.0,
            hmd_ft: Histogram::new(vec![
                0.0, 500.0, 1000.0, 2000.0, 3038.0, 6076.0, 12152.0, 18228.0, 1e9,
            ]),
            vmd_ft: Histogram::new(vec![
                0.0, 100.0, 200.0, 300.0, 500.0, 700.0, 900.0, 2000.0, 6000.0, 1e9,
            ]),
            rel_heading_deg: Histogram::new((0..=12).map(|k| -180.0 + 30.0 * k as f64).collect()),
            tca_s_min: f64::INFINITY,
            tca_s_max: f64::NEG_INFINITY,
            duration_s_min: f64::INFINITY,
            duration_s_max: f64::NEG_INFINITY,
        }
    }
}

impl SetSummary {
    /// Adds one encounter.
    pub fn add(&mut self, e: &Encounter) {
        self.count += 1;
        self.weight_sum += e.weight;
        self.weight_min = self.weight_min.min(e.weight);
        self.weight_max = self.weight_max.max(e.weight);
        if e.nominal.hmd_ft < 500.0 && e.nominal.vmd_ft < 100.0 {
            self.nmac_at_tca += 1;
            self.nmac_at_tca_weighted_fraction += e.weight; // normalised in `finish`
        }
        self.hmd_ft.add(e.nominal.hmd_ft, e.weight);
        self.vmd_ft.add(e.nominal.vmd_ft, e.weight);
        self.rel_heading_deg
            .add(e.nominal.rel_heading_rad.to_degrees(), e.weight);
        self.tca_s_min = self.tca_s_min.min(e.nominal.tca_s);
        self.tca_s_max = self.tca_s_max.max(e.nominal.tca_s);
        let duration = e.own.commands.len().min(e.intruder.commands.len()) as f64;
        self.duration_s_min = self.duration_s_min.min(duration);
        self.duration_s_max = self.duration_s_max.max(duration);
    }

    /// Normalises the weighted fraction (call once after the last `add`).
    pub fn finish(mut self) -> Self {
        if self.weight_sum > 0.0 {
            self.nmac_at_tca_weighted_fraction /= self.weight_sum;
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_bins_by_edges() {
        let mut h = Histogram::new(vec![0.0, 1.0, 2.0]);
        for (v, w) in [(-1.0, 1.0), (0.5, 2.0), (1.0, 3.0), (5.0, 4.0)] {
            h.add(v, w);
        }
        assert_eq!(h.counts, vec![2, 2]);
        assert_eq!(h.weights, vec![3.0, 7.0]);
    }
}
