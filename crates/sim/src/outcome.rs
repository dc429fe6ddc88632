//! The per-encounter record (one CSV row), the CSV files holding them, and the run summary.

use crate::error::SimError;
use crate::logic::Dimension;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// What happened in one encounter: one row of the simulation CSV.
///
/// Column names are the field names, in this order. `p_nmac` / `p_nmac_nominal` and the field
/// names shared with `casx_metrics::EncounterOutcome` mean the same there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EncounterRecord {
    /// Position of the encounter in its set file (the shard key).
    pub index: u64,
    /// The encounter's id (its random streams derive from it).
    pub id: u64,
    /// Importance weight.
    pub weight: f64,
    /// P(NMAC | CAS, altimetry model).
    pub p_nmac: f64,
    /// P(NMAC | no CAS, altimetry model) of the same encounter (its nominal flight).
    pub p_nmac_nominal: f64,
    /// Whether the flown trajectories had an NMAC (500 ft / 100 ft at one instant).
    pub nmac: bool,
    /// Whether the nominal trajectories had an NMAC.
    pub nmac_nominal: bool,
    /// Whether the ownship issued any advisory.
    pub alerted: bool,
    /// The ownship's first advisory (s), any dimension.
    pub first_alert_s: Option<f64>,
    /// Time from the first alert to the nominal CPA (s; positive = alert before CPA).
    pub alert_lead_s: Option<f64>,
    /// Minimum horizontal separation of the flight (ft).
    pub min_hsep_ft: f64,
    /// Minimum absolute vertical separation of the flight (ft).
    pub min_vsep_ft: f64,
    /// Horizontal separation at DEGAS's TCA (ft).
    pub hmd_ft: f64,
    /// Absolute vertical separation at DEGAS's TCA (ft).
    pub vmd_ft: f64,
    /// DEGAS's TCA (s).
    pub tca_s: f64,
    /// Time of minimum horizontal separation (s).
    pub cpa_s: f64,
    /// Intruder heading relative to ownship heading at CPA (deg, counter-clockwise, `[0, 360)`).
    pub rel_heading_deg: f64,
    /// Whether the ownship's speed logic alerted.
    pub speed_alerted: bool,
    /// First speed advisory (s).
    pub speed_first_alert_s: Option<f64>,
    /// Whether the ownship's horizontal logic alerted.
    pub horizontal_alerted: bool,
    /// First horizontal advisory (s).
    pub horizontal_first_alert_s: Option<f64>,
    /// Whether the ownship's vertical logic alerted.
    pub vertical_alerted: bool,
    /// First vertical advisory (s).
    pub vertical_first_alert_s: Option<f64>,
    /// Whether the intruder (when equipped) issued any advisory.
    pub intruder_alerted: bool,
    /// The intruder's first advisory (s).
    pub intruder_first_alert_s: Option<f64>,
    /// The ownship's advisory changes after each dimension's first alert, summed.
    pub advisory_changes: u32,
    /// The ownship's sense reversals.
    pub reversals: u32,
    /// The ownship's strengthenings.
    pub strengthenings: u32,
    /// Largest absolute cross-track deviation of the ownship from its nominal path (ft).
    pub cross_track_dev_ft: f64,
    /// Largest absolute vertical deviation of the ownship from its nominal path (ft).
    pub vertical_dev_ft: f64,
    /// Largest absolute along-track deviation of the ownship from its nominal path (ft).
    pub along_track_dev_ft: f64,
    /// The intruder's NACp category (8, 9, 10).
    pub intruder_nacp: u8,
    /// Speed dimension: advisory changes after its first alert (returns to COC included).
    pub speed_changes: u32,
    /// Speed dimension: strengthenings.
    pub speed_strengthenings: u32,
    /// Speed dimension: sense reversals.
    pub speed_reversals: u32,
    /// Speed dimension: advisories issued after a return to COC that followed an earlier alert.
    pub speed_realerts: u32,
    /// Speed dimension: the first change after its first alert (s).
    pub speed_first_change_s: Option<f64>,
    /// Speed dimension: seconds with a non-COC advisory in force.
    pub speed_alert_s: f64,
    /// Speed dimension: from its first alert to the end of its last second with a non-COC
    /// advisory (s).
    pub speed_alert_span_s: f64,
    /// Horizontal dimension: advisory changes after its first alert (returns to COC included).
    pub horizontal_changes: u32,
    /// Horizontal dimension: strengthenings.
    pub horizontal_strengthenings: u32,
    /// Horizontal dimension: sense reversals.
    pub horizontal_reversals: u32,
    /// Horizontal dimension: advisories issued after a return to COC that followed an earlier
    /// alert.
    pub horizontal_realerts: u32,
    /// Horizontal dimension: the first change after its first alert (s).
    pub horizontal_first_change_s: Option<f64>,
    /// Horizontal dimension: seconds with a non-COC advisory in force.
    pub horizontal_alert_s: f64,
    /// Horizontal dimension: from its first alert to the end of its last second with a non-COC
    /// advisory (s).
    pub horizontal_alert_span_s: f64,
    /// Vertical dimension: advisory changes after its first alert (returns to COC included).
    pub vertical_changes: u32,
    /// Vertical dimension: strengthenings.
    pub vertical_strengthenings: u32,
    /// Vertical dimension: sense reversals.
    pub vertical_reversals: u32,
    /// Vertical dimension: advisories issued after a return to COC that followed an earlier
    /// alert.
    pub vertical_realerts: u32,
    /// Vertical dimension: the first change after its first alert (s).
    pub vertical_first_change_s: Option<f64>,
    /// Vertical dimension: seconds with a non-COC advisory in force.
    pub vertical_alert_s: f64,
    /// Vertical dimension: from its first alert to the end of its last second with a non-COC
    /// advisory (s).
    pub vertical_alert_span_s: f64,
}

/// The ownship's advisory behaviour in one dimension of one encounter (the per-dimension
/// columns of [`EncounterRecord`]; see `docs/decisions/sim.md`, "Advisory behaviour").
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DimensionBehaviour {
    /// The dimension's first advisory (s); `None` when it never alerted.
    pub first_alert_s: Option<f64>,
    /// Changes of the advisory after the first alert, returns to COC included.
    pub changes: u32,
    /// Changes to a stronger advisory of the same sense.
    pub strengthenings: u32,
    /// Changes between non-COC advisories of opposite senses.
    pub reversals: u32,
    /// Advisories issued from COC after the first alert (each return to COC followed by a new
    /// alert counts once).
    pub realerts: u32,
    /// The first change after the first alert (s).
    pub first_change_s: Option<f64>,
    /// Seconds with a non-COC advisory in force.
    pub alert_s: f64,
    /// From the first alert to the end of the last second with a non-COC advisory in force
    /// (s): the alert's duration with its COC gaps included.
    pub alert_span_s: f64,
}

impl DimensionBehaviour {
    /// Whether the dimension alerted.
    pub fn alerted(&self) -> bool {
        self.first_alert_s.is_some()
    }
}

impl EncounterRecord {
    /// The ownship's advisory behaviour in one dimension.
    pub fn behaviour(&self, dimension: Dimension) -> DimensionBehaviour {
        match dimension {
            Dimension::Speed => DimensionBehaviour {
                first_alert_s: self.speed_first_alert_s,
                changes: self.speed_changes,
                strengthenings: self.speed_strengthenings,
                reversals: self.speed_reversals,
                realerts: self.speed_realerts,
                first_change_s: self.speed_first_change_s,
                alert_s: self.speed_alert_s,
                alert_span_s: self.speed_alert_span_s,
            },
            Dimension::Horizontal => DimensionBehaviour {
                first_alert_s: self.horizontal_first_alert_s,
                changes: self.horizontal_changes,
                strengthenings: self.horizontal_strengthenings,
                reversals: self.horizontal_reversals,
                realerts: self.horizontal_realerts,
                first_change_s: self.horizontal_first_change_s,
                alert_s: self.horizontal_alert_s,
                alert_span_s: self.horizontal_alert_span_s,
            },
            Dimension::Vertical => DimensionBehaviour {
                first_alert_s: self.vertical_first_alert_s,
                changes: self.vertical_changes,
                strengthenings: self.vertical_strengthenings,
                reversals: self.vertical_reversals,
                realerts: self.vertical_realerts,
                first_change_s: self.vertical_first_change_s,
                alert_s: self.vertical_alert_s,
                alert_span_s: self.vertical_alert_span_s,
            },
        }
    }
}

/// The CSV header line (without the newline), the field names in order.
pub const CSV_HEADER: &str = "index,id,weight,p_nmac,p_nmac_nominal,nmac,nmac_nominal,alerted,\
first_alert_s,alert_lead_s,min_hsep_ft,min_vsep_ft,hmd_ft,vmd_ft,tca_s,cpa_s,rel_heading_deg,\
speed_alerted,speed_first_alert_s,horizontal_alerted,horizontal_first_alert_s,vertical_alerted,\
vertical_first_alert_s,intruder_alerted,intruder_first_alert_s,advisory_changes,reversals,\
strengthenings,cross_track_dev_ft,vertical_dev_ft,along_track_dev_ft,intruder_nacp,\
speed_changes,speed_strengthenings,speed_reversals,speed_realerts,speed_first_change_s,\
speed_alert_s,speed_alert_span_s,horizontal_changes,horizontal_strengthenings,\
horizontal_reversals,horizontal_realerts,horizontal_first_change_s,horizontal_alert_s,\
horizontal_alert_span_s,vertical_changes,vertical_strengthenings,vertical_reversals,\
vertical_realerts,vertical_first_change_s,vertical_alert_s,vertical_alert_span_s";

/// The header of the simulation CSVs casx wrote before the per-dimension advisory columns
/// (`speed_changes` ... `vertical_alert_span_s`) were added: [`read_records`] refuses such a
/// file with [`SimError::OldRecordLayout`], so that a caller can fly the run again.
pub const CSV_HEADER_WITHOUT_BEHAVIOUR: &str = "index,id,weight,p_nmac,p_nmac_nominal,nmac,\
nmac_nominal,alerted,first_alert_s,alert_lead_s,min_hsep_ft,min_vsep_ft,hmd_ft,vmd_ft,tca_s,cpa_s,\
rel_heading_deg,speed_alerted,speed_first_alert_s,horizontal_alerted,horizontal_first_alert_s,\
vertical_alerted,vertical_first_alert_s,intruder_alerted,intruder_first_alert_s,advisory_changes,\
reversals,strengthenings,cross_track_dev_ft,vertical_dev_ft,along_track_dev_ft,intruder_nacp";

/// Writes records as CSV rows (header first), to any writer.
pub struct RecordWriter<W: Write> {
    inner: csv::Writer<W>,
}

impl<W: Write> RecordWriter<W> {
    /// A writer; the header line is written at once (so that an empty run still has one).
    ///
    /// # Errors
    /// The underlying I/O error.
    pub fn new(writer: W) -> std::io::Result<Self> {
        let mut inner = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(writer);
        inner
            .write_record(CSV_HEADER.split(','))
            .map_err(std::io::Error::other)?;
        Ok(Self { inner })
    }

    /// Write one record.
    ///
    /// # Errors
    /// The underlying I/O error, as [`std::io::Error`].
    pub fn write(&mut self, record: &EncounterRecord) -> std::io::Result<()> {
        self.inner.serialize(record).map_err(std::io::Error::other)
    }

    /// Flush and return the inner writer.
    ///
    /// # Errors
    /// The underlying I/O error.
    pub fn finish(self) -> std::io::Result<W> {
        self.inner
            .into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))
    }
}

/// Read every record of a simulation CSV file, checking the header.
///
/// # Errors
/// [`SimError::Io`] when the file cannot be read, [`SimError::OldRecordLayout`] when the header
/// is [`CSV_HEADER_WITHOUT_BEHAVIOUR`] (a file of an older casx), [`SimError::Csv`] naming the
/// line when the header is otherwise not [`CSV_HEADER`] or a row does not parse.
pub fn read_records(path: &Path) -> Result<Vec<EncounterRecord>, SimError> {
    let file = std::fs::File::open(path).map_err(|source| SimError::Io {
        path: path.into(),
        source,
    })?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(std::io::BufReader::new(file));
    let headers = reader.headers().map_err(|e| SimError::Csv {
        path: path.into(),
        line: 1,
        reason: e.to_string(),
    })?;
    let found = headers.iter().collect::<Vec<&str>>().join(",");
    if found == CSV_HEADER_WITHOUT_BEHAVIOUR {
        return Err(SimError::OldRecordLayout { path: path.into() });
    }
    if found != CSV_HEADER {
        return Err(SimError::Csv {
            path: path.into(),
            line: 1,
            reason: format!("header is not that of a casx simulation CSV; expected `{CSV_HEADER}`"),
        });
    }
    let mut records = Vec::new();
    for (i, row) in reader.deserialize::<EncounterRecord>().enumerate() {
        let record = row.map_err(|e| SimError::Csv {
            path: path.into(),
            line: i as u64 + 2,
            reason: e.to_string(),
        })?;
        records.push(record);
    }
    Ok(records)
}

/// Weighted figures over a run's records (the summary JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Summary {
    /// Number of encounters.
    pub encounters: u64,
    /// Sum of the weights.
    pub total_weight: f64,
    /// Weighted mean P(NMAC | CAS): `sum w p / sum w`.
    pub p_nmac_weighted: f64,
    /// Weighted mean P(NMAC | no CAS) of the same encounters.
    pub p_nmac_nominal_weighted: f64,
    /// `p_nmac_weighted / p_nmac_nominal_weighted` (`null` when the denominator is 0).
    pub risk_ratio: Option<f64>,
    /// Weighted fraction of encounters in which the ownship alerted.
    pub alert_rate: f64,
    /// Weighted fraction in which each of the ownship's dimensions (speed, horizontal,
    /// vertical) alerted.
    pub alert_rate_by_dimension: [f64; 3],
    /// Weighted fraction in which the intruder alerted.
    pub intruder_alert_rate: f64,
    /// Number of encounters whose flight had an NMAC.
    pub nmac_count: u64,
    /// Number of encounters whose nominal flight had an NMAC.
    pub nmac_nominal_count: u64,
    /// Weighted mean of the largest cross-track deviations (ft).
    pub mean_cross_track_dev_ft: f64,
    /// Weighted mean of the largest vertical deviations (ft).
    pub mean_vertical_dev_ft: f64,
}

impl Summary {
    /// The summary of a run's records (sums are taken in the order given: pass them in index
    /// order for bitwise-reproducible figures).
    pub fn of(records: &[EncounterRecord]) -> Self {
        let mut acc = SummaryAccumulator::default();
        records.iter().for_each(|r| acc.add(r));
        acc.finish()
    }
}

/// Builds a [`Summary`] one record at a time (a run's records need not be kept in memory).
#[derive(Debug, Clone, Default)]
pub struct SummaryAccumulator {
    s: Summary,
    p: f64,
    pn: f64,
    alert: f64,
    intruder: f64,
    dims: [f64; 3],
    cross_track: f64,
    vertical: f64,
}

impl SummaryAccumulator {
    /// Add one record.
    pub fn add(&mut self, r: &EncounterRecord) {
        let w = r.weight;
        let ind = |b: bool| if b { w } else { 0.0 };
        self.s.encounters += 1;
        self.s.total_weight += w;
        self.p += w * r.p_nmac;
        self.pn += w * r.p_nmac_nominal;
        self.alert += ind(r.alerted);
        self.intruder += ind(r.intruder_alerted);
        self.dims[0] += ind(r.speed_alerted);
        self.dims[1] += ind(r.horizontal_alerted);
        self.dims[2] += ind(r.vertical_alerted);
        self.cross_track += w * r.cross_track_dev_ft;
        self.vertical += w * r.vertical_dev_ft;
        self.s.nmac_count += u64::from(r.nmac);
        self.s.nmac_nominal_count += u64::from(r.nmac_nominal);
    }

    /// The summary of the records added.
    pub fn finish(&self) -> Summary {
        let mut s = self.s.clone();
        let tw = s.total_weight;
        if tw > 0.0 {
            s.p_nmac_weighted = self.p / tw;
            s.p_nmac_nominal_weighted = self.pn / tw;
            s.alert_rate = self.alert / tw;
            s.intruder_alert_rate = self.intruder / tw;
            s.alert_rate_by_dimension = self.dims.map(|d| d / tw);
            s.mean_cross_track_dev_ft = self.cross_track / tw;
            s.mean_vertical_dev_ft = self.vertical / tw;
            s.risk_ratio = (self.pn > 0.0).then(|| self.p / self.pn);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn record(
        index: u64,
        weight: f64,
        p: f64,
        pn: f64,
        alerted: bool,
    ) -> EncounterRecord {
        EncounterRecord {
            index,
            id: index + 100,
            weight,
            p_nmac: p,
            p_nmac_nominal: pn,
            nmac: p > 0.5,
            nmac_nominal: pn > 0.5,
            alerted,
            first_alert_s: alerted.then_some(12.0),
            alert_lead_s: alerted.then_some(28.0),
            min_hsep_ft: 321.5,
            min_vsep_ft: 0.1 + 0.2,
            hmd_ft: 321.5,
            vmd_ft: 10.0,
            tca_s: 40.25,
            cpa_s: 40.25,
            rel_heading_deg: 180.0,
            speed_alerted: false,
            speed_first_alert_s: None,
            horizontal_alerted: alerted,
            horizontal_first_alert_s: alerted.then_some(12.0),
            vertical_alerted: false,
            vertical_first_alert_s: None,
            intruder_alerted: false,
            intruder_first_alert_s: None,
            advisory_changes: 2,
            reversals: 0,
            strengthenings: 1,
            cross_track_dev_ft: 1234.5,
            vertical_dev_ft: 0.0,
            along_track_dev_ft: 3.25,
            intruder_nacp: 9,
            speed_changes: 0,
            speed_strengthenings: 0,
            speed_reversals: 0,
            speed_realerts: 0,
            speed_first_change_s: None,
            speed_alert_s: 0.0,
            speed_alert_span_s: 0.0,
            horizontal_changes: 2,
            horizontal_strengthenings: 1,
            horizontal_reversals: 0,
            horizontal_realerts: 1,
            horizontal_first_change_s: alerted.then_some(15.0),
            horizontal_alert_s: 7.0,
            horizontal_alert_span_s: 9.5,
            vertical_changes: 0,
            vertical_strengthenings: 0,
            vertical_reversals: 0,
            vertical_realerts: 0,
            vertical_first_change_s: None,
            vertical_alert_s: 0.0,
            vertical_alert_span_s: 0.0,
        }
    }

    #[test]
    fn csv_round_trip_is_exact() {
        let records = vec![
            record(0, 1.0, 0.25, 0.5, true),
            record(1, 2.5, 0.0, 1e-300, false),
        ];
        let mut w = RecordWriter::new(Vec::new()).unwrap();
        for r in &records {
            w.write(r).unwrap();
        }
        let bytes = w.finish().unwrap();
        let text = String::from_utf8(bytes.clone()).unwrap();
        assert!(text.starts_with(CSV_HEADER));
        assert_eq!(text.lines().count(), 3);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("r.csv");
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(read_records(&path).unwrap(), records);
    }

    #[test]
    fn a_file_of_the_older_layout_is_refused_by_name() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("old.csv");
        std::fs::write(&path, format!("{CSV_HEADER_WITHOUT_BEHAVIOUR}\n")).unwrap();
        let err = read_records(&path).unwrap_err();
        assert!(matches!(err, SimError::OldRecordLayout { .. }), "{err}");
        let text = err.to_string();
        assert!(
            text.contains("old.csv: line 1") && text.contains("fly the run again"),
            "{text}"
        );
        // The current header extends the older one by the per-dimension columns only.
        assert!(CSV_HEADER.starts_with(&format!("{CSV_HEADER_WITHOUT_BEHAVIOUR},speed_changes,")));
        // Any other header is a plain CSV error naming line 1.
        std::fs::write(&path, "index,id\n").unwrap();
        let err = read_records(&path).unwrap_err();
        assert!(matches!(err, SimError::Csv { line: 1, .. }), "{err}");
    }

    #[test]
    fn behaviour_reads_each_dimensions_columns() {
        let r = record(0, 1.0, 0.0, 0.0, true);
        assert_eq!(r.behaviour(Dimension::Speed), DimensionBehaviour::default());
        let h = r.behaviour(Dimension::Horizontal);
        assert_eq!(
            h,
            DimensionBehaviour {
                first_alert_s: Some(12.0),
                changes: 2,
                strengthenings: 1,
                reversals: 0,
                realerts: 1,
                first_change_s: Some(15.0),
                alert_s: 7.0,
                alert_span_s: 9.5,
            }
        );
        assert!(h.alerted() && !r.behaviour(Dimension::Vertical).alerted());
    }

    #[test]
    fn header_names_every_field() {
        // The serde field order must be the header's: serialise one record with headers on.
        let mut w = csv::Writer::from_writer(Vec::new());
        w.serialize(record(0, 1.0, 0.0, 0.0, false)).unwrap();
        let text = String::from_utf8(w.into_inner().unwrap()).unwrap();
        assert_eq!(text.lines().next().unwrap(), CSV_HEADER);
    }

    #[test]
    fn summary_hand_values() {
        // Weights 1 and 3; p 0.2 and 0.0; nominal 0.4 and 0.1; alerted only the second.
        // p_w = 0.2/4 = 0.05; pn_w = (0.4 + 0.3)/4 = 0.175; ratio 0.2/0.7; alert rate 3/4.
        let s = Summary::of(&[
            record(0, 1.0, 0.2, 0.4, false),
            record(1, 3.0, 0.0, 0.1, true),
        ]);
        assert_eq!(s.encounters, 2);
        assert!((s.p_nmac_weighted - 0.05).abs() < 1e-15);
        assert!((s.p_nmac_nominal_weighted - 0.175).abs() < 1e-15);
        assert!((s.risk_ratio.unwrap() - 0.2 / 0.7).abs() < 1e-15);
        assert_eq!(s.alert_rate, 0.75);
        assert_eq!(s.alert_rate_by_dimension, [0.0, 0.75, 0.0]);
    }
}
