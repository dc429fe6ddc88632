//! The states CSV of `casx policy`: a file of query rows (the columns of [`policy_columns`] in
//! any order, extra columns kept) read into checked queries, and the answered rows written back
//! with the advisory and every action's Q value. Every row is checked before any is answered: a
//! missing column or an invalid row is an error naming the file, the line and the column.

use std::fmt;

use crate::error::{LogicsError, Result};
use crate::online::OnlineLogic;
use crate::policy::{PolicyQuery, policy_columns};

/// Invalid rows an error lists (the count names all of them).
pub const MAX_REPORTED_ROWS: usize = 20;

/// One invalid row of a states CSV.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InvalidRow {
    /// The row's line in the file (1 is the header).
    pub line: u64,
    /// The column at fault, when one is (the checks of [`PolicyQuery::new`] name theirs in
    /// `reason`).
    pub column: Option<&'static str>,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for InvalidRow {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.column {
            Some(column) => write!(f, "line {}: column `{column}`: {}", self.line, self.reason),
            None => write!(f, "line {}: {}", self.line, self.reason),
        }
    }
}

/// The list of invalid rows in [`LogicsError::InvalidStates`]'s message: the first
/// [`MAX_REPORTED_ROWS`], one a line, then how many more there are.
pub(crate) fn invalid_rows_text(rows: &[InvalidRow]) -> String {
    let mut text = rows
        .iter()
        .take(MAX_REPORTED_ROWS)
        .map(InvalidRow::to_string)
        .collect::<Vec<_>>()
        .join("\n  ");
    let more = rows.len().saturating_sub(MAX_REPORTED_ROWS);
    if more > 0 {
        text.push_str(&format!("\n  ... and {more} more"));
    }
    text
}

/// A states CSV read for one table: its header and every row with its checked query.
#[derive(Debug, Clone)]
pub struct StatesFile {
    /// The header, as read (names trimmed).
    pub headers: csv::StringRecord,
    /// Every row, in file order, with its query.
    pub rows: Vec<(csv::StringRecord, PolicyQuery)>,
}

impl StatesFile {
    /// Reads a states CSV for `logic` (`file` names it in errors): its header and every row as a
    /// checked query (the checks are [`PolicyQuery::new`]'s, shared with the Python package).
    ///
    /// # Errors
    /// An unreadable header, a missing column, or any invalid row: then nothing is returned and
    /// the error lists the invalid rows (up to [`MAX_REPORTED_ROWS`]) with their line numbers.
    pub fn read(logic: &OnlineLogic, input: impl std::io::Read, file: &str) -> Result<Self> {
        let cols = policy_columns(logic.dimension());
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::Headers)
            .from_reader(input);
        let headers = reader
            .headers()
            .map_err(|e| LogicsError::StatesCsv {
                doing: "reading the header of",
                file: file.to_owned(),
                reason: e.to_string(),
            })?
            .clone();
        let mut idx = Vec::with_capacity(cols.len());
        for &column in cols {
            let i = headers.iter().position(|h| h == column).ok_or_else(|| {
                LogicsError::MissingStatesColumn {
                    file: file.to_owned(),
                    column,
                    dimension: logic.dimension(),
                    columns: cols.join(","),
                }
            })?;
            idx.push(i);
        }
        let mut invalid = Vec::new();
        let mut rows = Vec::new();
        for result in reader.records() {
            match result {
                Ok(record) => {
                    let line = record.position().map_or(0, |p| p.line());
                    match parse_row(logic, &idx, &record) {
                        Ok(parsed) => rows.push((record, parsed)),
                        Err((column, reason)) => invalid.push(InvalidRow {
                            line,
                            column,
                            reason,
                        }),
                    }
                }
                Err(e) => invalid.push(InvalidRow {
                    line: e.position().map_or(0, |p| p.line()),
                    column: None,
                    reason: format!("malformed CSV row: {e}"),
                }),
            }
        }
        if !invalid.is_empty() {
            return Err(LogicsError::InvalidStates {
                file: file.to_owned(),
                rows: invalid,
            });
        }
        Ok(Self { headers, rows })
    }

    /// The CSV of the answers: the input rows in order plus `advisory` and one `q_<ACTION>`
    /// column per action, each row looked up by [`OnlineLogic::policy`] (`raw`: the table
    /// alone).
    ///
    /// # Errors
    /// A row the CSV writer refuses (`file` names the input).
    pub fn answers(&self, logic: &OnlineLogic, raw: bool, file: &str) -> Result<Vec<u8>> {
        let err = |e: csv::Error| LogicsError::StatesCsv {
            doing: "writing the answers to",
            file: file.to_owned(),
            reason: e.to_string(),
        };
        let mut header = self.headers.clone();
        header.push_field("advisory");
        for a in logic.advisories() {
            header.push_field(&format!("q_{}", a.name));
        }
        let mut writer = csv::Writer::from_writer(Vec::new());
        writer.write_record(&header).map_err(err)?;
        let mut q = vec![0.0; logic.n_actions()];
        for (record, query) in &self.rows {
            let advisory = logic.policy(query, raw, &mut q);
            let mut out = record.clone();
            out.push_field(&logic.advisories()[advisory].name);
            for v in &q {
                out.push_field(&format!("{v}"));
            }
            writer.write_record(&out).map_err(err)?;
        }
        writer.into_inner().map_err(|e| err(e.into_error().into()))
    }
}

/// One row as a checked query, or the column at fault (if one is) and what is wrong.
fn parse_row(
    logic: &OnlineLogic,
    idx: &[usize],
    record: &csv::StringRecord,
) -> std::result::Result<PolicyQuery, (Option<&'static str>, String)> {
    let cols = policy_columns(logic.dimension());
    let mut numbers = [0.0f64; 6];
    for (k, (&name, &i)) in cols.iter().zip(idx).enumerate().take(cols.len() - 1) {
        let text = record.get(i).unwrap_or("").trim();
        numbers[k] = text
            .parse()
            .map_err(|_| (Some(name), format!("`{text}` is not a number")))?;
    }
    let prev_text = record.get(idx[cols.len() - 1]).unwrap_or("").trim();
    let prev = logic.advisory_index(prev_text).ok_or_else(|| {
        let names: Vec<&str> = logic.advisories().iter().map(|a| a.name.as_str()).collect();
        (
            Some("prev_adv"),
            format!(
                "`{prev_text}` is not an action of this table ({})",
                names.join(", ")
            ),
        )
    })?;
    PolicyQuery::new(logic.dimension(), &numbers[..cols.len() - 1], prev).map_err(|e| (None, e))
}
