//! `EncounterOutcome` reads the simulator's per-encounter CSV rows directly by column name (extra
//! columns are ignored), so the study needs no conversion code.

use casx_metrics::{EncounterOutcome, alert_rate, risk_ratio};

/// The column layout of `casx simulate` (crates/sim/src/outcome.rs `CSV_HEADER`) with two rows.
const CSV: &str = "index,id,weight,p_nmac,p_nmac_nominal,nmac,nmac_nominal,alerted,\
first_alert_s,alert_lead_s,min_hsep_ft,min_vsep_ft,hmd_ft,vmd_ft,tca_s,cpa_s,rel_heading_deg,\
speed_alerted,speed_first_alert_s,horizontal_alerted,horizontal_first_alert_s,vertical_alerted,\
vertical_first_alert_s,intruder_alerted,intruder_first_alert_s,advisory_changes,reversals,\
strengthenings,cross_track_dev_ft,vertical_dev_ft,along_track_dev_ft,intruder_nacp
0,17,2.5,0.25,0.5,true,true,true,12.0,28.0,300.0,40.0,310.0,45.0,40.0,40.5,178.0,true,12.0,false,,false,,false,,2,0,1,150.0,0.0,820.0,9
1,18,1.5,0.0,0.0,false,false,false,,,9000.0,800.0,9100.0,810.0,35.0,35.0,20.0,false,,false,,false,,false,,0,0,0,0.0,0.0,0.0,10
";

#[test]
fn simulator_rows_deserialize_by_column_name() {
    let mut reader = csv::Reader::from_reader(CSV.as_bytes());
    let rows: Vec<EncounterOutcome> = reader
        .deserialize()
        .collect::<Result<_, _>>()
        .expect("rows deserialize");
    assert_eq!(rows.len(), 2);
    let first = rows[0];
    assert_eq!(
        (first.id, first.weight, first.p_nmac, first.p_nmac_nominal),
        (17, 2.5, 0.25, 0.5)
    );
    assert!(first.nmac && first.alerted);
    assert_eq!(first.alert_lead_s, Some(28.0));
    assert_eq!(
        (
            first.rel_heading_deg,
            first.advisory_changes,
            first.strengthenings
        ),
        (178.0, 2, 1)
    );
    assert_eq!(
        (first.cross_track_dev_ft, first.along_track_dev_ft),
        (150.0, 820.0)
    );
    assert_eq!(rows[1].alert_lead_s, None);
    // (2.5 * 0.25 + 0) / (2.5 * 0.5 + 0) = 0.5; alerted weight 2.5 of 4.
    assert_eq!(risk_ratio(&rows).unwrap(), 0.5);
    assert_eq!(alert_rate(&rows).unwrap(), 0.625);
}
