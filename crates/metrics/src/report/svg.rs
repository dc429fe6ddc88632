//! A small SVG writer: shapes, text, linear scales, nice ticks and framed axes.

use std::fmt::Write as _;

use serde::{Deserialize, Serialize};

/// A rendered standalone SVG document.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Svg {
    /// Width in CSS pixels (the `width` attribute of the root element).
    pub width: u32,
    /// Height in CSS pixels (the `height` attribute of the root element).
    pub height: u32,
    /// The document text, from `<svg` to `</svg>`.
    pub markup: String,
}

/// Escapes `&`, `<`, `>`, `"` and `'` for XML/HTML text and attribute values.
pub fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            _ => out.push(c),
        }
    }
    out
}

/// Formats a coordinate with at most two decimals (keeps files small and diffs stable).
fn c(v: f64) -> String {
    let rounded = (v * 100.0).round() / 100.0;
    // Avoid "-0".
    if rounded == 0.0 {
        "0".into()
    } else {
        format!("{rounded}")
    }
}

/// Text anchor of a label.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Anchor {
    Start,
    Middle,
    End,
}

impl Anchor {
    fn as_str(self) -> &'static str {
        match self {
            Anchor::Start => "start",
            Anchor::Middle => "middle",
            Anchor::End => "end",
        }
    }
}

/// Builds one SVG document.
pub(crate) struct SvgWriter {
    width: u32,
    height: u32,
    body: String,
}

impl SvgWriter {
    /// A white canvas of the given size with an accessible title.
    pub(crate) fn new(width: u32, height: u32, title: &str) -> Self {
        let mut body = String::new();
        let _ = write!(body, "<title>{}</title>", escape(title));
        let _ = write!(
            body,
            r#"<rect x="0" y="0" width="{width}" height="{height}" fill="white"/>"#
        );
        Self {
            width,
            height,
            body,
        }
    }

    pub(crate) fn rect(&mut self, x: f64, y: f64, w: f64, h: f64, style: &str) {
        let _ = write!(
            self.body,
            r#"<rect x="{}" y="{}" width="{}" height="{}" {style}/>"#,
            c(x),
            c(y),
            c(w.max(0.0)),
            c(h.max(0.0))
        );
    }

    pub(crate) fn line(&mut self, x1: f64, y1: f64, x2: f64, y2: f64, style: &str) {
        let _ = write!(
            self.body,
            r#"<line x1="{}" y1="{}" x2="{}" y2="{}" {style}/>"#,
            c(x1),
            c(y1),
            c(x2),
            c(y2)
        );
    }

    pub(crate) fn circle(&mut self, cx: f64, cy: f64, r: f64, style: &str) {
        let _ = write!(
            self.body,
            r#"<circle cx="{}" cy="{}" r="{}" {style}/>"#,
            c(cx),
            c(cy),
            c(r)
        );
    }

    pub(crate) fn polygon(&mut self, points: &[(f64, f64)], style: &str) {
        let list: Vec<String> = points
            .iter()
            .map(|&(x, y)| format!("{},{}", c(x), c(y)))
            .collect();
        let _ = write!(
            self.body,
            r#"<polygon points="{}" {style}/>"#,
            list.join(" ")
        );
    }

    pub(crate) fn polyline(&mut self, points: &[(f64, f64)], style: &str) {
        if points.is_empty() {
            return;
        }
        let list: Vec<String> = points
            .iter()
            .map(|&(x, y)| format!("{},{}", c(x), c(y)))
            .collect();
        let _ = write!(
            self.body,
            r#"<polyline points="{}" fill="none" {style}/>"#,
            list.join(" ")
        );
    }

    pub(crate) fn text(&mut self, x: f64, y: f64, text: &str, size: f64, anchor: Anchor) {
        self.text_styled(x, y, text, size, anchor, "");
    }

    pub(crate) fn text_styled(
        &mut self,
        x: f64,
        y: f64,
        text: &str,
        size: f64,
        anchor: Anchor,
        style: &str,
    ) {
        let _ = write!(
            self.body,
            r#"<text x="{}" y="{}" font-size="{}" text-anchor="{}" {style}>{}</text>"#,
            c(x),
            c(y),
            c(size),
            anchor.as_str(),
            escape(text)
        );
    }

    /// Text rotated by -90 deg about its anchor (vertical axis labels).
    pub(crate) fn vertical_text(&mut self, x: f64, y: f64, text: &str, size: f64) {
        let _ = write!(
            self.body,
            r#"<text x="{x}" y="{y}" font-size="{}" text-anchor="middle" transform="rotate(-90 {x} {y})">{}</text>"#,
            c(size),
            escape(text),
            x = c(x),
            y = c(y),
        );
    }

    pub(crate) fn finish(self) -> Svg {
        let markup = format!(
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="Helvetica, Arial, sans-serif">{}</svg>"#,
            self.body,
            w = self.width,
            h = self.height
        );
        Svg {
            width: self.width,
            height: self.height,
            markup,
        }
    }
}

/// Maps a data interval onto a pixel interval.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LinearScale {
    pub(crate) d0: f64,
    pub(crate) d1: f64,
    pub(crate) r0: f64,
    pub(crate) r1: f64,
}

impl LinearScale {
    pub(crate) fn map(&self, v: f64) -> f64 {
        self.r0 + (v - self.d0) / (self.d1 - self.d0) * (self.r1 - self.r0)
    }
}

/// A "nice" tick step (1, 2 or 5 times a power of ten) giving about `target` intervals over `span`.
pub(crate) fn nice_step(span: f64, target: usize) -> f64 {
    let raw = span / target.max(1) as f64;
    let magnitude = 10f64.powf(raw.log10().floor());
    let fraction = raw / magnitude;
    // Round to the nearest of 1, 2, 5, 10 (Heckbert's "nice numbers").
    let nice = if fraction < 1.5 {
        1.0
    } else if fraction < 3.0 {
        2.0
    } else if fraction < 7.0 {
        5.0
    } else {
        10.0
    };
    nice * magnitude
}

/// The smallest nice number >= `v` on a grid of about `target` steps from 0 (an axis maximum).
pub(crate) fn nice_ceiling(v: f64, target: usize) -> f64 {
    if v <= 0.0 || !v.is_finite() {
        return 1.0;
    }
    let step = nice_step(v, target);
    (v / step - 1e-9).ceil() * step
}

/// Ticks at multiples of `step` within [lo, hi]; none for a non-finite or non-positive step.
pub(crate) fn ticks(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if !(step.is_finite() && step > 0.0) {
        return Vec::new();
    }
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick label with as many decimals as the step needs.
pub(crate) fn tick_label(v: f64, step: f64) -> String {
    // Steps are 1, 2 or 5 times a power of ten, so the power gives the decimals needed.
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10() - 1e-9).ceil().max(0.0) as usize
    };
    let label = format!("{v:.decimals$}");
    if label.starts_with('-') && label[1..].chars().all(|ch| ch == '0' || ch == '.') {
        label[1..].to_string()
    } else {
        label
    }
}

/// A rectangular plot area with its two scales.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Panel {
    pub(crate) left: f64,
    pub(crate) top: f64,
    pub(crate) width: f64,
    pub(crate) height: f64,
    pub(crate) x: LinearScale,
    pub(crate) y: LinearScale,
}

impl Panel {
    /// A panel at (left, top) of the given pixel size showing [x0, x1] x [y0, y1].
    pub(crate) fn new(
        left: f64,
        top: f64,
        width: f64,
        height: f64,
        (x0, x1): (f64, f64),
        (y0, y1): (f64, f64),
    ) -> Self {
        Self {
            left,
            top,
            width,
            height,
            x: LinearScale {
                d0: x0,
                d1: x1,
                r0: left,
                r1: left + width,
            },
            y: LinearScale {
                d0: y0,
                d1: y1,
                r0: top + height,
                r1: top,
            },
        }
    }

    pub(crate) fn px(&self, x: f64) -> f64 {
        self.x.map(x)
    }

    pub(crate) fn py(&self, y: f64) -> f64 {
        self.y.map(y)
    }

    pub(crate) fn bottom(&self) -> f64 {
        self.top + self.height
    }

    pub(crate) fn right(&self) -> f64 {
        self.left + self.width
    }
}

/// Axis decoration of a panel.
pub(crate) struct AxisSpec<'a> {
    pub(crate) title: &'a str,
    pub(crate) x_label: &'a str,
    pub(crate) y_label: &'a str,
    pub(crate) x_step: f64,
    pub(crate) y_step: f64,
    pub(crate) grid: bool,
}

/// Draws the frame, grid, ticks, tick labels, axis labels and title of a panel.
/// The x axis's ticks and labels every `step` over `range` (data units), with vertical grid
/// lines when `grid` is set.
pub(crate) fn draw_x_ticks(
    svg: &mut SvgWriter,
    panel: &Panel,
    range: (f64, f64),
    step: f64,
    grid: bool,
) {
    for x in ticks(range.0, range.1, step) {
        let px = panel.px(x);
        if grid {
            svg.line(
                px,
                panel.top,
                px,
                panel.bottom(),
                r##"stroke="#e4e4e4" stroke-width="1""##,
            );
        }
        svg.line(
            px,
            panel.bottom(),
            px,
            panel.bottom() + 4.0,
            r#"stroke="black""#,
        );
        svg.text(
            px,
            panel.bottom() + 16.0,
            &tick_label(x, step),
            11.0,
            Anchor::Middle,
        );
    }
}

pub(crate) fn draw_axes(svg: &mut SvgWriter, panel: &Panel, spec: &AxisSpec<'_>) {
    let (x0, x1) = (panel.x.d0.min(panel.x.d1), panel.x.d0.max(panel.x.d1));
    let (y0, y1) = (panel.y.d0.min(panel.y.d1), panel.y.d0.max(panel.y.d1));
    draw_x_ticks(svg, panel, (x0, x1), spec.x_step, spec.grid);
    for y in ticks(y0, y1, spec.y_step) {
        let py = panel.py(y);
        if spec.grid {
            svg.line(
                panel.left,
                py,
                panel.right(),
                py,
                r##"stroke="#e4e4e4" stroke-width="1""##,
            );
        }
        svg.line(panel.left - 4.0, py, panel.left, py, r#"stroke="black""#);
        svg.text(
            panel.left - 7.0,
            py + 4.0,
            &tick_label(y, spec.y_step),
            11.0,
            Anchor::End,
        );
    }
    svg.rect(
        panel.left,
        panel.top,
        panel.width,
        panel.height,
        r#"fill="none" stroke="black" stroke-width="1""#,
    );
    svg.text(
        panel.left + panel.width / 2.0,
        panel.bottom() + 36.0,
        spec.x_label,
        12.0,
        Anchor::Middle,
    );
    svg.vertical_text(
        panel.left - 48.0,
        panel.top + panel.height / 2.0,
        spec.y_label,
        12.0,
    );
    if !spec.title.is_empty() {
        svg.text_styled(
            panel.left + panel.width / 2.0,
            panel.top - 10.0,
            spec.title,
            13.0,
            Anchor::Middle,
            r#"font-weight="bold""#,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_and_ceilings() {
        assert_eq!(nice_step(1.0, 5), 0.2);
        assert_eq!(nice_step(0.45, 5), 0.1);
        assert_eq!(nice_step(360.0, 8), 50.0);
        assert!((nice_ceiling(0.676, 7) - 0.7).abs() < 1e-12);
        assert!((nice_ceiling(0.0973, 5) - 0.1).abs() < 1e-12);
        assert_eq!(nice_ceiling(0.0, 5), 1.0);
    }

    #[test]
    fn ticks_and_labels() {
        let t = ticks(0.0, 1.0, 0.2);
        assert_eq!(t.len(), 6);
        assert_eq!(tick_label(t[3], 0.2), "0.6");
        assert_eq!(tick_label(0.005, 0.005), "0.005");
        assert_eq!(tick_label(0.02, 0.01), "0.02");
        assert_eq!(tick_label(90.0, 45.0), "90");
        assert_eq!(tick_label(-0.0, 0.1), "0.0");
    }

    #[test]
    fn escapes_markup() {
        assert_eq!(
            escape(r#"a<b & "c">'"#),
            "a&lt;b &amp; &quot;c&quot;&gt;&#39;"
        );
    }

    #[test]
    fn writer_sets_size_attributes() {
        let mut w = SvgWriter::new(120, 80, "t & t");
        w.text(1.0, 2.0, "x<y", 10.0, Anchor::Start);
        let svg = w.finish();
        assert!(
            svg.markup
                .starts_with(r#"<svg xmlns="http://www.w3.org/2000/svg" width="120" height="80""#)
        );
        assert!(svg.markup.contains("<title>t &amp; t</title>"));
        assert!(svg.markup.contains(">x&lt;y</text>"));
        assert!(svg.markup.ends_with("</svg>"));
    }
}
