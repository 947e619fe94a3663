//! Heat maps of a binned field, panels side by side on one grid: the speed–acceleration
//! frequency distributions of a population and a cycle, and their difference.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::line::{attr_escape, plot_frame, Lines, PixelMap};
use super::{render, text_style, tick, Svg, INK, LABEL_PX, MUTED, TICK_PX};
use crate::ReportError;

/// How a panel's values map to colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum HeatScale {
    /// White at 0 to dark blue at the panel's largest value (shares, counts).
    Sequential,
    /// Blue below 0, white at 0, red above, symmetric about 0 (differences).
    Diverging,
}

/// One panel: a value per cell, row-major over x bins (`values[ix * ny + iy]`).
#[derive(Debug, Clone)]
pub struct HeatPanel<'a> {
    /// The panel's heading.
    pub label: &'a str,
    pub values: &'a [f64],
    pub scale: HeatScale,
}

/// Panels side by side over the same bins.
#[derive(Debug, Clone)]
pub struct HeatMap<'a> {
    pub title: &'a str,
    /// x axis with unit (`speed (km/h)`).
    pub x_label: &'a str,
    /// y axis with unit (`acceleration (m/s²)`).
    pub y_label: &'a str,
    /// What a cell's value is, with unit (`share of time (%)`); in each cell's read-out.
    pub value_label: &'a str,
    /// x bin edges, `nx + 1` increasing values.
    pub x_edges: &'a [f64],
    /// y bin edges, `ny + 1` increasing values.
    pub y_edges: &'a [f64],
    pub panels: Vec<HeatPanel<'a>>,
    /// Leave out the rows and columns where every panel is 0 (but keep at least one).
    pub crop: bool,
    pub size: (u32, u32),
}

/// The colour of `v` on `scale` whose end is `max` (> 0).
fn colour(v: f64, max: f64, scale: HeatScale) -> RGBColor {
    let mix = |a: (f64, f64, f64), b: (f64, f64, f64), f: f64| {
        let f = f.clamp(0.0, 1.0);
        RGBColor(
            (a.0 + f * (b.0 - a.0)).round() as u8,
            (a.1 + f * (b.1 - a.1)).round() as u8,
            (a.2 + f * (b.2 - a.2)).round() as u8,
        )
    };
    const WHITE_: (f64, f64, f64) = (247.0, 247.0, 247.0);
    // ColorBrewer RdBu's ends (#2166ac, #b2182b), readable by most colour-blind readers.
    const BLUE: (f64, f64, f64) = (33.0, 102.0, 172.0);
    const RED: (f64, f64, f64) = (178.0, 24.0, 43.0);
    // A square root spreads the many small shares of a distribution over more of the scale.
    match scale {
        HeatScale::Sequential => mix(WHITE_, BLUE, (v / max).max(0.0).sqrt()),
        HeatScale::Diverging if v < 0.0 => mix(WHITE_, BLUE, (-v / max).sqrt()),
        HeatScale::Diverging => mix(WHITE_, RED, (v / max).sqrt()),
    }
}

fn hex(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// The first and one past the last index of `keep` that is true, or the whole range if none.
fn span(keep: impl Iterator<Item = bool>, n: usize) -> (usize, usize) {
    let k: Vec<bool> = keep.collect();
    match (k.iter().position(|&b| b), k.iter().rposition(|&b| b)) {
        (Some(a), Some(b)) => (a, b + 1),
        _ => (0, n),
    }
}

/// Draws a [`HeatMap`]. Each panel's cells are one `<g class="dc-cells">` of `<rect>`s, each
/// with its value in `data-v` and a `<title>` read-out (bin ranges and value) that the report's
/// script shows on hover.
pub fn heat_map(c: &HeatMap<'_>) -> Result<Svg, ReportError> {
    let (nx, ny) = (
        c.x_edges.len().saturating_sub(1),
        c.y_edges.len().saturating_sub(1),
    );
    if nx == 0 || ny == 0 || c.panels.is_empty() {
        return Err(ReportError::NoData {
            chart: c.title.to_string(),
        });
    }
    for p in &c.panels {
        if p.values.len() != nx * ny {
            return Err(ReportError::LengthMismatch {
                chart: c.title.to_string(),
                series: p.label.to_string(),
                x_len: nx * ny,
                y_len: p.values.len(),
            });
        }
    }
    let nonzero = |ix: usize, iy: usize| c.panels.iter().any(|p| p.values[ix * ny + iy] != 0.0);
    let ((x0, x1), (y0, y1)) = if c.crop {
        (
            span((0..nx).map(|ix| (0..ny).any(|iy| nonzero(ix, iy))), nx),
            span((0..ny).map(|iy| (0..nx).any(|ix| nonzero(ix, iy))), ny),
        )
    } else {
        ((0, nx), (0, ny))
    };
    let x_range = (c.x_edges[x0], c.x_edges[x1]);
    let y_range = (c.y_edges[y0], c.y_edges[y1]);
    let mut lines = Lines::default();
    let svg = render(c.title, c.size, &[], |area| {
        let panels = area.split_evenly((1, c.panels.len()));
        for (k, p) in c.panels.iter().enumerate() {
            let Some(panel) = panels.get(k) else { break };
            let max = p
                .values
                .iter()
                .map(|v| v.abs())
                .filter(|v| v.is_finite())
                .fold(0.0, f64::max);
            let max = if max > 0.0 { max } else { 1.0 };
            let (head, body) = panel.split_vertically(58);
            head.draw(&Text::new(
                p.label.to_string(),
                (96, 4),
                text_style(LABEL_PX, INK).pos(Pos::new(HPos::Left, VPos::Top)),
            ))?;
            // The colour scale: a strip from its low end to its high end, labelled.
            let lo = if p.scale == HeatScale::Diverging {
                -max
            } else {
                0.0
            };
            let (sx, sw, sy) = (96, 160, 30);
            for i in 0..32 {
                let v = lo + (max - lo) * (i as f64 + 0.5) / 32.0;
                let a = sx + sw * i / 32;
                let b = sx + sw * (i + 1) / 32;
                head.draw(&Rectangle::new(
                    [(a, sy), (b, sy + 10)],
                    colour(v, max, p.scale).filled(),
                ))?;
            }
            let unit = unit_of(c.value_label);
            for (v, x, anchor) in [(lo, sx - 4, HPos::Right), (max, sx + sw + 4, HPos::Left)] {
                head.draw(&Text::new(
                    format!("{} {unit}", tick(v)),
                    (x, sy + 5),
                    text_style(TICK_PX, MUTED).pos(Pos::new(anchor, VPos::Center)),
                ))?;
            }
            let mut chart = plot_frame(&body, x_range, y_range, c.x_label, c.y_label)?;
            let map = PixelMap::of(&chart, x_range, y_range);
            let mut cells = String::new();
            for ix in x0..x1 {
                for iy in y0..y1 {
                    let v = p.values[ix * ny + iy];
                    if v == 0.0 || !v.is_finite() {
                        continue;
                    }
                    let (xa, ya) = map.px(c.x_edges[ix], c.y_edges[iy + 1]);
                    let (xb, yb) = map.px(c.x_edges[ix + 1], c.y_edges[iy]);
                    cells.push_str(&format!(
                        "<rect x=\"{xa:.2}\" y=\"{ya:.2}\" width=\"{:.2}\" height=\"{:.2}\" \
                         fill=\"{}\" data-v=\"{v}\"><title>{}–{} {}, {}–{} {}: {} {unit}</title></rect>",
                        xb - xa,
                        yb - ya,
                        hex(colour(v, max, p.scale)),
                        tick(c.x_edges[ix]),
                        tick(c.x_edges[ix + 1]),
                        attr_escape(unit_of(c.x_label)),
                        tick(c.y_edges[iy]),
                        tick(c.y_edges[iy + 1]),
                        attr_escape(unit_of(c.y_label)),
                        value_text(v)
                    ));
                }
            }
            lines.push(
                &mut chart,
                (x_range.0, y_range.1),
                format!(
                    "<g class=\"dc-cells\" data-series=\"{}\" data-x=\"{}\" data-y=\"{}\" \
                     data-v=\"{}\" data-map=\"{}\" data-panel=\"{k}\">{cells}</g>",
                    attr_escape(p.label),
                    attr_escape(c.x_label),
                    attr_escape(c.y_label),
                    attr_escape(c.value_label),
                    map.attr()
                ),
            )?;
        }
        Ok(())
    })?;
    Ok(svg.splice(&lines.svg))
}

/// The unit in a label's closing brackets: `speed (km/h)` → `km/h`.
fn unit_of(label: &str) -> &str {
    label
        .rsplit_once('(')
        .map_or("", |(_, u)| u.trim_end_matches(')'))
}

/// A cell's value for reading: three significant decimals for small shares.
fn value_text(v: f64) -> String {
    if v.abs() >= 1.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.3}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colours_run_from_white_through_the_scale() {
        assert_eq!(
            colour(0.0, 2.0, HeatScale::Sequential),
            RGBColor(247, 247, 247)
        );
        assert_eq!(
            colour(2.0, 2.0, HeatScale::Sequential),
            RGBColor(33, 102, 172)
        );
        assert_eq!(
            colour(-2.0, 2.0, HeatScale::Diverging),
            RGBColor(33, 102, 172)
        );
        assert_eq!(
            colour(2.0, 2.0, HeatScale::Diverging),
            RGBColor(178, 24, 43)
        );
        assert_eq!(
            colour(0.0, 2.0, HeatScale::Diverging),
            RGBColor(247, 247, 247)
        );
    }

    #[test]
    fn cells_carry_their_values_and_crop_to_the_data() {
        // 4 × 2 bins, one non-zero cell in each panel: x bin 1 (5–10), y bin 0 and 1.
        let xe = [0.0, 5.0, 10.0, 15.0, 20.0];
        let ye = [-0.5, 0.0, 0.5];
        let a = [0.0, 0.0, 60.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let b = [0.0, 0.0, 0.0, 40.0, 0.0, 0.0, 0.0, 0.0];
        let svg = heat_map(&HeatMap {
            title: "t",
            x_label: "speed (km/h)",
            y_label: "acceleration (m/s²)",
            value_label: "share of time (%)",
            x_edges: &xe,
            y_edges: &ye,
            panels: vec![
                HeatPanel {
                    label: "a",
                    values: &a,
                    scale: HeatScale::Sequential,
                },
                HeatPanel {
                    label: "b",
                    values: &b,
                    scale: HeatScale::Diverging,
                },
            ],
            crop: true,
            size: (800, 300),
        })
        .unwrap();
        let s = svg.as_str();
        assert_eq!(s.matches("class=\"dc-cells\"").count(), 2);
        assert!(s.contains("data-v=\"60\""), "{s}");
        assert!(s.contains("5–10 km/h, -0.5–0 m/s²: 60.00 %"));
        assert!(s.contains("5–10 km/h, 0–0.5 m/s²: 40.00 %"));
        assert_eq!(s.matches("<title>").count(), 2, "zero cells are not drawn");
    }
}
