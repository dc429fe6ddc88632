//! The self-contained HTML report: sections of text, inline SVG figures and tables.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

use super::svg::{Svg, escape};
use crate::error::{MetricsError, Result};

/// A figure of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportFigure {
    /// Element id, unique in the report (letters, digits, `-`, `_`), e.g. `fig-eu`.
    pub id: String,
    /// The figure.
    pub svg: Svg,
    /// Caption under the figure.
    pub caption: String,
}

/// A table of the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportTable {
    /// Caption above the table.
    pub caption: String,
    /// Column headings.
    pub header: Vec<String>,
    /// Rows of cells (as text).
    pub rows: Vec<Vec<String>>,
}

/// One piece of a section, drawn in order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Block {
    /// A paragraph of plain text.
    Paragraph(String),
    /// A figure.
    Figure(ReportFigure),
    /// A table.
    Table(ReportTable),
    /// A list of links to pages beside the report (`href` relative to it), each with its text.
    Links(Vec<ReportLink>),
}

/// A link of the report to a file beside it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportLink {
    /// Where it points, relative to the report (`figures/encounter-llcem-eu-s.html`).
    pub href: String,
    /// What it says.
    pub text: String,
}

/// A titled section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ReportSection {
    /// Section heading.
    pub heading: String,
    /// Its content, in order.
    pub blocks: Vec<Block>,
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Page title and top heading.
    pub title: String,
    /// Paragraphs under the title (run parameters, provenance).
    pub intro: Vec<String>,
    /// Warnings shown under the intro in a highlighted box (results a reader must not trust
    /// without reading them); empty for none.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// The sections.
    pub sections: Vec<ReportSection>,
}

const STYLE: &str = ".casx-warning{border:2px solid #c0392b;background:#fdecea;padding:.2em 1em;margin:1em 0}\
.casx-warning strong{color:#c0392b}body{font-family:Helvetica,Arial,sans-serif;margin:2em auto;max-width:1060px;\
color:#222;line-height:1.4;padding:0 1em}h1{font-size:1.6em}h2{font-size:1.25em;border-bottom:1px solid #ccc;\
padding-bottom:.2em;margin-top:2em}figure{margin:1.2em 0}figure svg{display:block;max-width:none}\
figcaption{font-size:.9em;color:#444;margin-top:.4em;max-width:900px}table{border-collapse:collapse;\
margin:1em 0;font-size:.9em}caption{text-align:left;font-weight:bold;padding-bottom:.3em}\
th,td{border:1px solid #bbb;padding:.25em .6em;text-align:right}th{background:#f2f2f2}\
td:first-child,th:first-child{text-align:left}nav ul{columns:2}";

fn check_id(id: &str, seen: &mut Vec<String>) -> Result<()> {
    let valid = !id.is_empty()
        && id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !valid {
        return Err(MetricsError::InvalidFigureData {
            figure: "report",
            reason: format!("figure id `{id}` is invalid (expected letters, digits, `-`, `_`)"),
        });
    }
    if seen.iter().any(|s| s == id) {
        return Err(MetricsError::InvalidFigureData {
            figure: "report",
            reason: format!("figure id `{id}` is used twice (expected unique ids)"),
        });
    }
    seen.push(id.to_string());
    Ok(())
}

fn render_table(out: &mut String, table: &ReportTable) {
    out.push_str("<table>");
    let _ = write!(out, "<caption>{}</caption>", escape(&table.caption));
    out.push_str("<thead><tr>");
    for h in &table.header {
        let _ = write!(out, "<th>{}</th>", escape(h));
    }
    out.push_str("</tr></thead><tbody>");
    for row in &table.rows {
        out.push_str("<tr>");
        for cell in row {
            let _ = write!(out, "<td>{}</td>", escape(cell));
        }
        out.push_str("</tr>");
    }
    out.push_str("</tbody></table>\n");
}

/// Renders the report as one self-contained HTML page (inline SVG and CSS, no scripts, no external
/// resources). Each figure is a `<figure class="casx-figure" id=.. data-width=.. data-height=..>`
/// holding its `<svg>`, so tools can find every figure and its intended size.
///
/// # Errors
/// Figure ids that are empty, have other characters than letters, digits, `-`, `_`, or repeat.
pub fn render_html(report: &Report) -> Result<String> {
    let mut out = String::new();
    let _ = write!(
        out,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
         <title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<h1>{}</h1>\n",
        escape(&report.title),
        escape(&report.title)
    );
    for p in &report.intro {
        let _ = writeln!(out, "<p>{}</p>", escape(p));
    }
    if !report.warnings.is_empty() {
        out.push_str("<div class=\"casx-warning\" role=\"alert\">\n");
        for w in &report.warnings {
            let _ = writeln!(out, "<p><strong>Warning:</strong> {}</p>", escape(w));
        }
        out.push_str("</div>\n");
    }
    if report.sections.len() > 1 {
        out.push_str("<nav><ul>");
        for (i, s) in report.sections.iter().enumerate() {
            let _ = write!(
                out,
                "<li><a href=\"#section-{}\">{}</a></li>",
                i + 1,
                escape(&s.heading)
            );
        }
        out.push_str("</ul></nav>\n");
    }
    let mut ids = Vec::new();
    for (i, section) in report.sections.iter().enumerate() {
        let _ = writeln!(
            out,
            "<section id=\"section-{}\">\n<h2>{}</h2>",
            i + 1,
            escape(&section.heading)
        );
        for block in &section.blocks {
            match block {
                Block::Paragraph(text) => {
                    let _ = writeln!(out, "<p>{}</p>", escape(text));
                }
                Block::Figure(figure) => {
                    check_id(&figure.id, &mut ids)?;
                    let _ = writeln!(
                        out,
                        "<figure class=\"casx-figure\" id=\"{}\" data-width=\"{}\" data-height=\"{}\">\n{}\n\
                         <figcaption>{}</figcaption>\n</figure>",
                        figure.id,
                        figure.svg.width,
                        figure.svg.height,
                        figure.svg.markup,
                        escape(&figure.caption)
                    );
                }
                Block::Table(table) => render_table(&mut out, table),
                Block::Links(links) => {
                    out.push_str("<ul>\n");
                    for link in links {
                        let _ = writeln!(
                            out,
                            "<li><a href=\"{}\">{}</a></li>",
                            escape(&link.href),
                            escape(&link.text)
                        );
                    }
                    out.push_str("</ul>\n");
                }
            }
        }
        out.push_str("</section>\n");
    }
    out.push_str("</body>\n</html>\n");
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn links_are_listed_with_escaped_targets_and_texts() {
        let report = Report {
            title: "t".into(),
            intro: Vec::new(),
            warnings: Vec::new(),
            sections: vec![ReportSection {
                heading: "Highest-risk encounters".into(),
                blocks: vec![Block::Links(vec![
                    ReportLink {
                        href: "figures/encounter-llcem-eu-s.html".into(),
                        text: "S: encounter 7".into(),
                    },
                    ReportLink {
                        href: "a\"b.html".into(),
                        text: "<S&V>".into(),
                    },
                ])],
            }],
        };
        let html = render_html(&report).unwrap();
        assert!(html.contains(
            "<ul>\n<li><a href=\"figures/encounter-llcem-eu-s.html\">S: encounter 7</a></li>\n\
             <li><a href=\"a&quot;b.html\">&lt;S&amp;V&gt;</a></li>\n</ul>\n"
        ));
    }
}
