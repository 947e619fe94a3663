//! Charts as SVG text, drawn with plotters' SVG backend.
//!
//! Each chart kind is a plain struct of borrowed data (slices of `f64`, labelled series) and a
//! function that turns it into an [`Svg`]. Text stays `<text>` in the SVG; layout is measured with
//! the bundled font ([`crate::FONT_TTF`]).

mod bar;
mod contour;
mod heat;
mod line;
mod route;
mod trace;

pub use bar::{bar_chart, BarChart, BarSeries};
pub use contour::contour;
pub use heat::{heat_map, HeatMap, HeatPanel, HeatScale};
pub use line::{line_chart, scatter_chart, LineChart, RefLine, ScatterChart, Series, Style};
pub use route::{route_map, RouteMap};
pub use trace::{speed_trace, Span, SpeedTrace};

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::ReportError;

/// One rendered chart: a complete, standalone SVG document.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Svg {
    text: String,
    width_px: u32,
    height_px: u32,
}

impl Svg {
    /// The SVG document text.
    pub fn as_str(&self) -> &str {
        &self.text
    }

    /// Width and height in CSS pixels.
    pub fn size_px(&self) -> (u32, u32) {
        (self.width_px, self.height_px)
    }

    /// The SVG rasterised with the bundled font, `scale` device pixels per CSS pixel, as PNG bytes.
    #[cfg(feature = "png")]
    pub fn to_png(&self, scale: f32) -> Result<Vec<u8>, ReportError> {
        crate::png::render(&self.text, scale)
    }
}

impl Svg {
    /// The same chart with `id` on its root element (letters, digits, `-` and `_` kept, others
    /// replaced), so a page and its script can find it.
    pub fn with_id(mut self, id: &str) -> Svg {
        let id: String = id
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '-'
                }
            })
            .collect();
        if let Some(at) = self.text.find("<svg ") {
            self.text.insert_str(at + 5, &format!("id=\"{id}\" "));
        }
        self
    }

    /// The marker text that [`Svg::splice`] replaces with element `i`.
    pub(crate) fn marker(i: usize) -> String {
        format!("@@dc{i}@@")
    }

    /// Replaces the `<text>` element holding each marker with its element, so hand-written
    /// elements keep their place in the drawing order.
    pub(crate) fn splice(mut self, elements: &[String]) -> Svg {
        for (i, e) in elements.iter().enumerate() {
            let marker = Svg::marker(i);
            let Some(at) = self.text.find(&marker) else {
                continue;
            };
            let start = self.text[..at].rfind("<text").unwrap_or(at);
            let end = self.text[at..]
                .find("</text>")
                .map_or(at + marker.len(), |e| at + e + "</text>".len());
            self.text.replace_range(start..end, e);
        }
        self
    }
}

impl std::fmt::Display for Svg {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.text)
    }
}

/// The colours of series, in order: Tableau 10, distinguishable in print and by most colour-blind
/// readers, and dark enough on white.
pub(crate) const PALETTE: [RGBColor; 10] = [
    RGBColor(0x4e, 0x79, 0xa7),
    RGBColor(0xf2, 0x8e, 0x2b),
    RGBColor(0xe1, 0x57, 0x59),
    RGBColor(0x76, 0xb7, 0xb2),
    RGBColor(0x59, 0xa1, 0x4f),
    RGBColor(0xed, 0xc9, 0x48),
    RGBColor(0xb0, 0x7a, 0xa1),
    RGBColor(0xff, 0x9d, 0xa7),
    RGBColor(0x9c, 0x75, 0x5f),
    RGBColor(0xba, 0xb0, 0xac),
];

/// The `i`-th series colour, repeating after ten.
pub(crate) fn palette(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// The `i`-th series colour as CSS hex (`#4e79a7`), for tables that refer to a chart's series.
pub fn palette_hex(i: usize) -> String {
    let RGBColor(r, g, b) = palette(i);
    format!("#{r:02x}{g:02x}{b:02x}")
}

pub(crate) const INK: RGBColor = RGBColor(0x22, 0x22, 0x22);
pub(crate) const MUTED: RGBColor = RGBColor(0x66, 0x66, 0x66);
pub(crate) const GRID_BOLD: RGBColor = RGBColor(0xdd, 0xdd, 0xdd);
pub(crate) const GRID_LIGHT: RGBColor = RGBColor(0xf0, 0xf0, 0xf0);
pub(crate) const LIMIT: RGBColor = RGBColor(0xb2, 0x18, 0x2b);

pub(crate) const TITLE_PX: u32 = 19;
pub(crate) const LABEL_PX: u32 = 16;
pub(crate) const TICK_PX: u32 = 14;
pub(crate) const LEGEND_PX: u32 = 15;

/// Default size of a time-series chart in CSS pixels.
pub const DEFAULT_SIZE: (u32, u32) = (960, 400);

pub(crate) type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
pub(crate) type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// How a legend entry's key is drawn.
#[derive(Clone, Copy)]
pub(crate) enum Key {
    Line,
    Dashed,
    Block,
    Outline,
    Dot,
}

pub(crate) struct LegendEntry {
    pub label: String,
    pub color: RGBAColor,
    pub key: Key,
}

pub(crate) fn text_style(px: u32, color: RGBColor) -> TextStyle<'static> {
    ("sans-serif", px as f64).into_font().color(&color)
}

/// Renders a chart: white page, title, a wrapped legend row under it, then `body` in what is left.
pub(crate) fn render(
    title: &str,
    size: (u32, u32),
    legend: &[LegendEntry],
    body: impl FnOnce(&Area<'_>) -> DrawResult,
) -> Result<Svg, ReportError> {
    crate::font::register();
    let mut text = String::new();
    let result: DrawResult = (|| {
        let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
        root.fill(&WHITE)?;
        let legend_rows = layout_legend(&root, legend, size.0)?;
        let header_px = 12 + TITLE_PX as i32 + 10 + legend_rows.len() as i32 * 24;
        let (header, rest) = root.split_vertically(header_px);
        header.draw(&Text::new(
            title.to_string(),
            (16, 12),
            text_style(TITLE_PX, INK).pos(Pos::new(HPos::Left, VPos::Top)),
        ))?;
        for (row, entries) in legend_rows.iter().enumerate() {
            let y = 12 + TITLE_PX as i32 + 10 + row as i32 * 24 + 10;
            for (x, e) in entries {
                draw_key(&header, *x, y, e)?;
                header.draw(&Text::new(
                    e.label.clone(),
                    (*x + 30, y),
                    text_style(LEGEND_PX, INK).pos(Pos::new(HPos::Left, VPos::Center)),
                ))?;
            }
        }
        body(&rest)?;
        root.present()?;
        Ok(())
    })();
    result.map_err(|e| ReportError::Draw {
        chart: title.to_string(),
        message: e.to_string(),
    })?;
    // plotters leaves SVG's default mitred joins, which throw spikes far past the data where a
    // noisy trace turns back on itself; round joins and caps end each line where it ends.
    let text = text.replace(
        "<polyline ",
        "<polyline stroke-linejoin=\"round\" stroke-linecap=\"round\" ",
    );
    Ok(Svg {
        text,
        width_px: size.0,
        height_px: size.1,
    })
}

/// Legend entries of one row with their left edge (px).
type LegendRow<'e> = Vec<(i32, &'e LegendEntry)>;

/// Places legend entries left to right, wrapping at the page width.
fn layout_legend<'e>(
    root: &Area<'_>,
    legend: &'e [LegendEntry],
    width: u32,
) -> Result<Vec<LegendRow<'e>>, Box<dyn std::error::Error>> {
    let mut rows: Vec<LegendRow<'e>> = Vec::new();
    let mut x = 16;
    let style = text_style(LEGEND_PX, INK);
    for e in legend {
        let (w, _) = root.estimate_text_size(&e.label, &style)?;
        let need = 30 + w as i32 + 22;
        if rows.is_empty() || (x + need > width as i32 - 16 && x > 16) {
            rows.push(Vec::new());
            x = 16;
        }
        if let Some(row) = rows.last_mut() {
            row.push((x, e));
        }
        x += need;
    }
    Ok(rows)
}

fn draw_key(area: &Area<'_>, x: i32, y: i32, e: &LegendEntry) -> DrawResult {
    match e.key {
        Key::Line => area.draw(&PathElement::new(
            vec![(x, y), (x + 24, y)],
            e.color.stroke_width(3),
        ))?,
        Key::Dashed => {
            for i in 0..3 {
                let x0 = x + i * 9;
                area.draw(&PathElement::new(
                    vec![(x0, y), (x0 + 6, y)],
                    e.color.stroke_width(2),
                ))?;
            }
        }
        Key::Block => area.draw(&Rectangle::new(
            [(x, y - 7), (x + 24, y + 7)],
            e.color.filled(),
        ))?,
        Key::Outline => area.draw(&Rectangle::new(
            [(x + 1, y - 6), (x + 23, y + 6)],
            e.color.stroke_width(2),
        ))?,
        Key::Dot => area.draw(&Circle::new((x + 12, y), 4, e.color.filled()))?,
    }
    Ok(())
}

/// A tick label: at most three decimals, no trailing zeros, no "-0".
pub(crate) fn tick(v: f64) -> String {
    let a = v.abs();
    let s = if a >= 1000.0 || a == 0.0 {
        format!("{v:.0}")
    } else if a >= 10.0 {
        format!("{v:.1}")
    } else if a >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    };
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" {
        "0".to_string()
    } else {
        s
    }
}

/// An axis range covering `lo..hi` with a little air; a flat range is widened so it can be drawn.
pub(crate) fn padded(lo: f64, hi: f64, pad: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= f64::EPSILON * hi.abs().max(1.0) {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return (lo - d, hi + d);
    }
    (lo - span * pad, hi + span * pad)
}

/// Smallest and largest finite value, or `None` if there is none.
pub(crate) fn finite_range(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((lo.min(v), hi.max(v))),
        })
}

/// Splits `(x, y)` into runs of finite points (a NaN breaks a line) and thins each run to at most
/// about `2 * buckets` points, keeping each bucket's minimum and maximum so no peak is lost.
pub(crate) fn polyline_runs(x: &[f64], y: &[f64], buckets: usize) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut run: Vec<(f64, f64)> = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            run.push((a, b));
        } else if !run.is_empty() {
            runs.push(std::mem::take(&mut run));
        }
    }
    if !run.is_empty() {
        runs.push(run);
    }
    let (Some(lo), Some(hi)) = (
        runs.first().and_then(|r| r.first()).map(|p| p.0),
        runs.last().and_then(|r| r.last()).map(|p| p.0),
    ) else {
        return runs;
    };
    let total: usize = runs.iter().map(Vec::len).sum();
    if total <= 3 * buckets || hi <= lo {
        return runs;
    }
    let width = (hi - lo) / buckets as f64;
    runs.into_iter().map(|r| thin(&r, lo, width)).collect()
}

fn thin(run: &[(f64, f64)], lo: f64, width: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i < run.len() {
        let bucket = ((run[i].0 - lo) / width).floor();
        let start = i;
        let (mut imin, mut imax) = (i, i);
        while i < run.len() && ((run[i].0 - lo) / width).floor() == bucket {
            if run[i].1 < run[imin].1 {
                imin = i;
            }
            if run[i].1 > run[imax].1 {
                imax = i;
            }
            i += 1;
        }
        let end = i - 1;
        let mut keep = [start, imin, imax, end];
        keep.sort_unstable();
        let mut last = usize::MAX;
        for k in keep {
            if k != last {
                out.push(run[k]);
                last = k;
            }
        }
    }
    out
}

/// Checks every series has as many x as y values.
pub(crate) fn check_lengths(
    chart: &str,
    series: &str,
    x: &[f64],
    y: &[f64],
) -> Result<(), ReportError> {
    if x.len() == y.len() {
        Ok(())
    } else {
        Err(ReportError::LengthMismatch {
            chart: chart.to_string(),
            series: series.to_string(),
            x_len: x.len(),
            y_len: y.len(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short_and_clean() {
        assert_eq!(tick(0.0), "0");
        assert_eq!(tick(-0.0001), "0");
        assert_eq!(tick(1500.0), "1500");
        assert_eq!(tick(12.5), "12.5");
        assert_eq!(tick(40.0), "40");
        assert_eq!(tick(2.25), "2.25");
        assert_eq!(tick(0.125), "0.125");
        assert_eq!(tick(-0.5), "-0.5");
    }

    #[test]
    fn thinning_keeps_every_peak_and_both_ends() {
        // 10 000 points of a sawtooth with one spike; 100 buckets.
        let x: Vec<f64> = (0..10_000).map(f64::from).collect();
        let mut y: Vec<f64> = x.iter().map(|v| v % 7.0).collect();
        y[4321] = 100.0;
        y[777] = -50.0;
        let runs = polyline_runs(&x, &y, 100);
        assert_eq!(runs.len(), 1);
        let r = &runs[0];
        assert!(r.len() <= 400, "{} points", r.len());
        assert_eq!(r.first(), Some(&(0.0, 0.0)));
        assert_eq!(r.last(), Some(&(9999.0, 9999.0 % 7.0)));
        assert!(r.contains(&(4321.0, 100.0)));
        assert!(r.contains(&(777.0, -50.0)));
        assert!(r.windows(2).all(|w| w[0].0 < w[1].0), "x stays ordered");
    }

    #[test]
    fn nan_breaks_a_line() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, 2.0, f64::NAN, 4.0, 5.0];
        let runs = polyline_runs(&x, &y, 100);
        assert_eq!(
            runs,
            vec![vec![(0.0, 1.0), (1.0, 2.0)], vec![(3.0, 4.0), (4.0, 5.0)]]
        );
    }

    #[test]
    fn flat_ranges_are_widened() {
        assert_eq!(padded(0.0, 0.0, 0.05), (-1.0, 1.0));
        assert_eq!(padded(10.0, 10.0, 0.05), (9.0, 11.0));
        assert_eq!(padded(0.0, 100.0, 0.05), (-5.0, 105.0));
    }
}
