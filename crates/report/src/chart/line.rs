//! Line, area and scatter charts over a numeric x axis.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{
    check_lengths, finite_range, padded, palette, polyline_runs, render, text_style, tick, Area,
    DrawResult as Drawn, Key, LegendEntry, Svg, DEFAULT_SIZE, GRID_BOLD, GRID_LIGHT, INK, LABEL_PX,
    LIMIT, MUTED, TICK_PX,
};
use crate::ReportError;

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Style {
    /// A solid line.
    #[default]
    Line,
    /// A dashed line.
    Dashed,
    /// A line with the area down to zero tinted.
    Area,
    /// Unconnected dots (a scatter plot).
    Points,
    /// A line with a dot on every point (few points, e.g. a sweep).
    LineMarkers,
}

/// One labelled series of `(x, y)` points; a NaN in either breaks the line.
#[derive(Debug, Clone, Copy)]
pub struct Series<'a> {
    /// Legend text, with the unit where the axis does not say it.
    pub label: &'a str,
    /// X values.
    pub x: &'a [f64],
    /// Y values, as many as `x`.
    pub y: &'a [f64],
    /// How to draw it.
    pub style: Style,
    /// Index into the palette; by default the series' position.
    pub color: Option<usize>,
}

impl<'a> Series<'a> {
    /// A solid line.
    pub fn new(label: &'a str, x: &'a [f64], y: &'a [f64]) -> Self {
        Series {
            label,
            x,
            y,
            style: Style::Line,
            color: None,
        }
    }

    /// The same series drawn another way.
    pub fn style(mut self, style: Style) -> Self {
        self.style = style;
        self
    }

    /// The same series in palette colour `i`.
    pub fn color(mut self, i: usize) -> Self {
        self.color = Some(i);
        self
    }
}

/// A horizontal reference line, e.g. a motor limit.
#[derive(Debug, Clone, Copy)]
pub struct RefLine<'a> {
    /// Text drawn at its right end and in the legend.
    pub label: &'a str,
    /// Its y value.
    pub y: f64,
}

/// A chart of one or more series against a shared numeric x axis.
#[derive(Debug, Clone)]
pub struct LineChart<'a> {
    /// Title at the top.
    pub title: &'a str,
    /// X axis description with unit, e.g. `time (s)`.
    pub x_label: &'a str,
    /// Y axis description with unit.
    pub y_label: &'a str,
    /// The series, drawn in order.
    pub series: Vec<Series<'a>>,
    /// Horizontal reference lines.
    pub ref_lines: Vec<RefLine<'a>>,
    /// Whether the y axis must include zero.
    pub include_zero: bool,
    /// Draw the series last to first (the legend keeps their order), so that a small series
    /// listed first ends up on top of larger ones.
    pub draw_reversed: bool,
    /// Draw each series in its own panel (small multiples), stacked under one another with the
    /// same x and y axes, each titled by its label; the reference lines appear in every panel.
    pub panels: bool,
    /// Size in CSS pixels (with `panels`, the height of the whole stack).
    pub size: (u32, u32),
}

impl<'a> LineChart<'a> {
    /// An empty chart with the default size, y axis including zero.
    pub fn new(title: &'a str, x_label: &'a str, y_label: &'a str) -> Self {
        LineChart {
            title,
            x_label,
            y_label,
            series: Vec::new(),
            ref_lines: Vec::new(),
            include_zero: true,
            draw_reversed: false,
            panels: false,
            size: DEFAULT_SIZE,
        }
    }

    /// One panel per series; see [`LineChart::panels`].
    pub fn panels(mut self) -> Self {
        self.panels = true;
        self
    }

    /// Adds a series.
    pub fn series(mut self, s: Series<'a>) -> Self {
        self.series.push(s);
        self
    }

    /// Adds a horizontal reference line.
    pub fn ref_line(mut self, label: &'a str, y: f64) -> Self {
        self.ref_lines.push(RefLine { label, y });
        self
    }

    /// Lets the y axis start away from zero (e.g. for SoC).
    pub fn free_y(mut self) -> Self {
        self.include_zero = false;
        self
    }

    /// Draws the series last to first; see [`LineChart::draw_reversed`].
    pub fn reversed(mut self) -> Self {
        self.draw_reversed = true;
        self
    }

    /// Sets the size in CSS pixels.
    pub fn size(mut self, width_px: u32, height_px: u32) -> Self {
        self.size = (width_px, height_px);
        self
    }
}

/// Draws a [`LineChart`].
pub fn line_chart(c: &LineChart<'_>) -> Result<Svg, ReportError> {
    for s in &c.series {
        check_lengths(c.title, s.label, s.x, s.y)?;
    }
    let no_data = || ReportError::NoData {
        chart: c.title.to_string(),
    };
    let xs = finite_range(c.series.iter().flat_map(|s| {
        s.x.iter()
            .zip(s.y)
            .filter(|p| p.1.is_finite())
            .map(|p| *p.0)
    }))
    .ok_or_else(no_data)?;
    let ys = finite_range(
        c.series
            .iter()
            .flat_map(|s| {
                s.x.iter()
                    .zip(s.y)
                    .filter(|p| p.0.is_finite())
                    .map(|p| *p.1)
            })
            .chain(c.ref_lines.iter().map(|r| r.y))
            .chain(c.include_zero.then_some(0.0)),
    )
    .ok_or_else(no_data)?;
    let scattered = c
        .series
        .iter()
        .any(|s| matches!(s.style, Style::Points | Style::LineMarkers));
    let x_range = if scattered {
        padded(xs.0, xs.1, 0.03)
    } else {
        padded(xs.0, xs.1, 0.0)
    };
    let mut y_range = padded(ys.0, ys.1, 0.06);
    // Keep a zero baseline on the axis rather than slightly inside it.
    if c.include_zero && ys.0 >= 0.0 {
        y_range.0 = 0.0;
    }

    let mut legend: Vec<LegendEntry> = c
        .series
        .iter()
        .enumerate()
        .map(|(i, s)| LegendEntry {
            label: s.label.to_string(),
            color: palette(s.color.unwrap_or(i)).to_rgba(),
            key: match s.style {
                Style::Line | Style::LineMarkers => Key::Line,
                Style::Dashed => Key::Dashed,
                Style::Area => Key::Block,
                Style::Points => Key::Dot,
            },
        })
        .collect();
    legend.extend(c.ref_lines.iter().map(|r| LegendEntry {
        label: r.label.to_string(),
        color: LIMIT.to_rgba(),
        key: Key::Dashed,
    }));
    // A single series needs no legend: the axis says what it is; panels carry their own titles.
    if (c.series.len() == 1 && c.ref_lines.is_empty()) || (c.panels && c.ref_lines.is_empty()) {
        legend.clear();
    }
    if c.panels {
        legend.retain(|e| {
            matches!(e.key, Key::Dashed) && c.ref_lines.iter().any(|r| r.label == e.label)
        });
    }

    let mut lines = Lines::default();
    let svg = render(c.title, c.size, &legend, |area| {
        let mut order: Vec<(usize, &Series<'_>)> = c.series.iter().enumerate().collect();
        if c.draw_reversed {
            order.reverse();
        }
        if c.panels {
            let n = c.series.len().max(1);
            let panels = area.split_evenly((n, 1));
            for (k, s) in c.series.iter().enumerate() {
                let Some(panel) = panels.get(k) else { break };
                let (head, body) = panel.split_vertically(22);
                head.draw(&Text::new(
                    s.label.to_string(),
                    (96, 4),
                    text_style(LABEL_PX, INK).pos(Pos::new(HPos::Left, VPos::Top)),
                ))?;
                let mut chart = plot_frame(&body, x_range, y_range, c.x_label, c.y_label)?;
                let map = PixelMap::of(&chart, x_range, y_range);
                let ctx = LineCtx {
                    x_label: c.x_label,
                    y_label: c.y_label,
                    panel: Some(k),
                    width_px: c.size.0 as usize,
                };
                draw_series(&mut chart, &map, &ctx, k, s, &mut lines)?;
                draw_ref_lines(&mut chart, &map, c, x_range, &[])?;
            }
            return Ok(());
        }
        let mut chart = plot_frame(area, x_range, y_range, c.x_label, c.y_label)?;
        let map = PixelMap::of(&chart, x_range, y_range);
        let ctx = LineCtx {
            x_label: c.x_label,
            y_label: c.y_label,
            panel: None,
            width_px: c.size.0 as usize,
        };
        for (i, s) in order {
            draw_series(&mut chart, &map, &ctx, i, s, &mut lines)?;
        }
        // Where the data is, in pixels: every point, and along lines between them, so a
        // reference line's label can keep clear of it.
        let mut points: Vec<(f64, f64)> = Vec::new();
        for s in &c.series {
            let pts: Vec<(f64, f64)> =
                s.x.iter()
                    .zip(s.y)
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .map(|p| map.px(*p.0, *p.1))
                    .collect();
            let steps = if pts.len() > 2000 || s.style == Style::Points {
                1
            } else {
                16
            };
            for w in pts.windows(2) {
                for k in 0..steps {
                    let f = k as f64 / steps as f64;
                    points.push((
                        w[0].0 + f * (w[1].0 - w[0].0),
                        w[0].1 + f * (w[1].1 - w[0].1),
                    ));
                }
            }
            points.extend(pts.last());
        }
        draw_ref_lines(&mut chart, &map, c, x_range, &points)?;
        Ok(())
    })?;
    Ok(svg.splice(&lines.svg))
}

/// What every line of a chart is told about its chart, for its data attributes.
struct LineCtx<'a> {
    x_label: &'a str,
    y_label: &'a str,
    panel: Option<usize>,
    width_px: usize,
}

/// Lines drawn by hand at sub-pixel precision: plotters' SVG backend rounds every coordinate
/// to a whole pixel, which turns a slowly changing curve (state of charge, a steady-state
/// torque curve) into a staircase. Each is drawn as a marker text and spliced in afterwards.
#[derive(Default)]
pub(crate) struct Lines {
    pub svg: Vec<String>,
}

impl Lines {
    /// Places a marker for the next line in the SVG's drawing order and keeps the line.
    pub(crate) fn push(
        &mut self,
        chart: &mut Frame<'_, '_>,
        at: (f64, f64),
        element: String,
    ) -> Drawn {
        let marker = Svg::marker(self.svg.len());
        chart
            .plotting_area()
            .draw(&Text::new(marker, at, text_style(TICK_PX, INK)))?;
        self.svg.push(element);
        Ok(())
    }
}

/// Data → SVG pixel coordinates of one plot area, unrounded.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PixelMap {
    x: (f64, f64, f64, f64),
    y: (f64, f64, f64, f64),
}

impl PixelMap {
    /// The map of `chart`, read from where plotters puts the corners of its ranges.
    pub(crate) fn of(chart: &Frame<'_, '_>, x: (f64, f64), y: (f64, f64)) -> Self {
        let (a0, b0) = chart.backend_coord(&(x.0, y.0));
        let (a1, b1) = chart.backend_coord(&(x.1, y.1));
        PixelMap {
            x: (x.0, x.1, f64::from(a0), f64::from(a1)),
            y: (y.0, y.1, f64::from(b0), f64::from(b1)),
        }
    }

    pub(crate) fn px(&self, x: f64, y: f64) -> (f64, f64) {
        let m = |v: f64, (lo, hi, p0, p1): (f64, f64, f64, f64)| {
            if hi == lo {
                p0
            } else {
                p0 + (v - lo) / (hi - lo) * (p1 - p0)
            }
        };
        (m(x, self.x), m(y, self.y))
    }

    /// `data-map`: x_lo x_hi px_0 px_1 y_lo y_hi py_0 py_1, what a script needs to read values
    /// back from pixels.
    pub(crate) fn attr(&self) -> String {
        let (a, b) = (self.x, self.y);
        format!(
            "{} {} {} {} {} {} {} {}",
            a.0, a.1, a.2, a.3, b.0, b.1, b.2, b.3
        )
    }
}

/// Escapes text for an XML attribute.
pub(crate) fn attr_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn hex(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

fn draw_series(
    chart: &mut Frame<'_, '_>,
    map: &PixelMap,
    ctx: &LineCtx<'_>,
    i: usize,
    s: &Series<'_>,
    lines: &mut Lines,
) -> Drawn {
    let color = palette(s.color.unwrap_or(i));
    let runs = match s.style {
        Style::Points | Style::LineMarkers => polyline_runs(s.x, s.y, usize::MAX / 4),
        _ => polyline_runs(s.x, s.y, ctx.width_px),
    };
    let line_svg = |run: &[(f64, f64)], dashed: bool| {
        let points: Vec<String> = run
            .iter()
            .map(|&(x, y)| {
                let (a, b) = map.px(x, y);
                format!("{a:.2},{b:.2}")
            })
            .collect();
        format!(
            "<polyline class=\"dc-line\" data-series=\"{}\" data-x=\"{}\" data-y=\"{}\" \
             data-map=\"{}\"{} fill=\"none\" stroke=\"{}\" stroke-width=\"2\"{} \
             stroke-linejoin=\"round\" stroke-linecap=\"round\" points=\"{}\"/>",
            attr_escape(s.label),
            attr_escape(ctx.x_label),
            attr_escape(ctx.y_label),
            map.attr(),
            ctx.panel
                .map_or_else(String::new, |k| format!(" data-panel=\"{k}\"")),
            hex(color),
            if dashed {
                " stroke-dasharray=\"7 5\""
            } else {
                ""
            },
            points.join(" ")
        )
    };
    for run in runs {
        let Some(&first) = run.first() else { continue };
        match s.style {
            Style::Line => lines.push(chart, first, line_svg(&run, false))?,
            Style::Dashed => lines.push(chart, first, line_svg(&run, true))?,
            Style::Area => {
                chart.draw_series(
                    AreaSeries::new(run.iter().copied(), 0.0, color.mix(0.22))
                        .border_style(TRANSPARENT.stroke_width(0)),
                )?;
                lines.push(chart, first, line_svg(&run, false))?;
            }
            Style::Points => {
                let dots: Vec<String> = run
                    .iter()
                    .map(|&(x, y)| {
                        let (a, b) = map.px(x, y);
                        format!("<circle cx=\"{a:.1}\" cy=\"{b:.1}\" r=\"2\"/>")
                    })
                    .collect();
                lines.push(
                    chart,
                    first,
                    format!(
                        "<g class=\"dc-dots\" data-series=\"{}\" data-x=\"{}\" data-y=\"{}\" \
                         data-map=\"{}\" fill=\"{}\" fill-opacity=\"0.55\">{}</g>",
                        attr_escape(s.label),
                        attr_escape(ctx.x_label),
                        attr_escape(ctx.y_label),
                        map.attr(),
                        hex(color),
                        dots.concat()
                    ),
                )?;
            }
            Style::LineMarkers => {
                lines.push(chart, first, line_svg(&run, false))?;
                chart.draw_series(run.into_iter().map(|p| Circle::new(p, 4, color.filled())))?;
            }
        }
    }
    Ok(())
}

/// The reference lines and their labels. A label goes at whichever end of its line, above or
/// below it, covers none of `points` (pixel positions of dots), so it never sits on the data.
fn draw_ref_lines(
    chart: &mut Frame<'_, '_>,
    map: &PixelMap,
    c: &LineChart<'_>,
    x_range: (f64, f64),
    points: &[(f64, f64)],
) -> Drawn {
    for r in &c.ref_lines {
        chart.draw_series(DashedLineSeries::new(
            [(x_range.0, r.y), (x_range.1, r.y)],
            7,
            5,
            LIMIT.stroke_width(2),
        ))?;
        let style = text_style(TICK_PX, LIMIT);
        let (w, h) = chart
            .plotting_area()
            .estimate_text_size(r.label, &style)
            .unwrap_or((r.label.len() as u32 * 8, TICK_PX));
        let (w, h) = (f64::from(w), f64::from(h));
        let (xl, y) = map.px(x_range.0, r.y);
        let (xr, _) = map.px(x_range.1, r.y);
        // Candidate boxes (left, top, right, bottom) in pixels, the preferred first.
        let boxes = [
            (
                HPos::Right,
                VPos::Bottom,
                (xr - 6.0 - w, y - 4.0 - h, xr - 6.0, y - 4.0),
            ),
            (
                HPos::Right,
                VPos::Top,
                (xr - 6.0 - w, y + 4.0, xr - 6.0, y + 4.0 + h),
            ),
            (
                HPos::Left,
                VPos::Bottom,
                (xl + 6.0, y - 4.0 - h, xl + 6.0 + w, y - 4.0),
            ),
            (
                HPos::Left,
                VPos::Top,
                (xl + 6.0, y + 4.0, xl + 6.0 + w, y + 4.0 + h),
            ),
        ];
        let covered = |b: &(f64, f64, f64, f64)| {
            points
                .iter()
                .filter(|p| {
                    p.0 >= b.0 - 6.0 && p.0 <= b.2 + 6.0 && p.1 >= b.1 - 6.0 && p.1 <= b.3 + 6.0
                })
                .count()
        };
        let best = boxes
            .iter()
            .min_by_key(|b| covered(&b.2))
            .copied()
            .unwrap_or(boxes[0]);
        let (hpos, vpos, _) = best;
        let (at_x, dx) = match hpos {
            HPos::Left => (x_range.0, 6),
            _ => (x_range.1, -6),
        };
        let dy = match vpos {
            VPos::Top => 4,
            _ => -4,
        };
        chart.plotting_area().draw(
            &(EmptyElement::at((at_x, r.y))
                + Text::new(
                    r.label.to_string(),
                    (dx, dy),
                    style.pos(Pos::new(hpos, vpos)),
                )),
        )?;
    }
    Ok(())
}

pub(crate) type Frame<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Axes, grid and tick labels in the shared style; a dark zero line when zero is inside.
pub(crate) fn plot_frame<'a, 'b>(
    area: &'a Area<'b>,
    x: (f64, f64),
    y: (f64, f64),
    x_label: &str,
    y_label: &str,
) -> Result<Frame<'a, 'b>, Box<dyn std::error::Error>> {
    let mut chart = ChartBuilder::on(area)
        .margin_left(10)
        .margin_right(28)
        .margin_top(8)
        .margin_bottom(6)
        .x_label_area_size(50)
        .y_label_area_size(78)
        .build_cartesian_2d(x.0..x.1, y.0..y.1)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .axis_desc_style(text_style(LABEL_PX, INK))
        .label_style(text_style(TICK_PX, MUTED))
        .bold_line_style(GRID_BOLD)
        .light_line_style(GRID_LIGHT)
        .max_light_lines(1)
        .axis_style(MUTED)
        .x_labels(10)
        .y_labels(8)
        .x_label_formatter(&|v| tick(*v))
        .y_label_formatter(&|v| tick(*v))
        .draw()?;
    if y.0 < 0.0 && y.1 > 0.0 {
        chart.draw_series(LineSeries::new(
            [(x.0, 0.0), (x.1, 0.0)],
            MUTED.stroke_width(1),
        ))?;
    }
    Ok(chart)
}

/// A scatter plot: [`LineChart`] with every series drawn as dots.
#[derive(Debug, Clone)]
pub struct ScatterChart<'a>(pub LineChart<'a>);

/// Draws a [`ScatterChart`].
pub fn scatter_chart(c: &ScatterChart<'_>) -> Result<Svg, ReportError> {
    let mut inner = c.0.clone();
    for s in &mut inner.series {
        s.style = Style::Points;
    }
    line_chart(&inner)
}
