//! The route as a map-like polyline, coloured by speed.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::{
    check_lengths, finite_range, render, text_style, tick, Key, LegendEntry, Svg, INK, LABEL_PX,
    MUTED, TICK_PX,
};
use crate::ReportError;

/// Mean Earth radius (m), IUGG; a local flat projection needs no better over a city.
const EARTH_RADIUS_M: f64 = 6_371_008.8;

/// Below this speed a fix is taken as standing still, km/h.
const STANDING_KMH: f64 = 1.0;

/// Colour steps the polyline is drawn in; neighbouring points of one step share a `<polyline>`.
const STEPS: usize = 32;

/// A route drawn on a local east/north grid in km, each stretch coloured by its speed.
#[derive(Debug, Clone)]
pub struct RouteMap<'a> {
    /// Title at the top.
    pub title: &'a str,
    /// Latitude of each point (degrees).
    pub lat_deg: &'a [f64],
    /// Longitude of each point (degrees).
    pub lon_deg: &'a [f64],
    /// Speed at each point (km/h).
    pub speed_kmh: &'a [f64],
    /// Size in CSS pixels.
    pub size: (u32, u32),
}

impl<'a> RouteMap<'a> {
    /// A route map of the default size (960 × 640).
    pub fn new(
        title: &'a str,
        lat_deg: &'a [f64],
        lon_deg: &'a [f64],
        speed_kmh: &'a [f64],
    ) -> Self {
        RouteMap {
            title,
            lat_deg,
            lon_deg,
            speed_kmh,
            size: (960, 640),
        }
    }
}

/// East and north of (`lat0`, `lon0`) in km on a local equirectangular projection (good to a
/// fraction of a percent over a city); longitude differences wrap into ±180°.
pub(crate) fn local_km(lat: f64, lon: f64, lat0: f64, lon0: f64) -> (f64, f64) {
    let km_per_deg = std::f64::consts::PI / 180.0 * EARTH_RADIUS_M / 1000.0;
    let cos0 = lat0.to_radians().cos();
    let dlon = (lon - lon0 + 540.0).rem_euclid(360.0) - 180.0;
    (dlon * km_per_deg * cos0, (lat - lat0) * km_per_deg)
}

/// Viridis, cut before its palest yellow so fast stretches stay visible on the map background.
fn speed_color(f: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (0x44, 0x01, 0x54),
        (0x47, 0x2d, 0x7b),
        (0x3b, 0x52, 0x8b),
        (0x2c, 0x72, 0x8e),
        (0x21, 0x91, 0x8c),
        (0x28, 0xae, 0x80),
        (0x5e, 0xc9, 0x62),
        (0xad, 0xdc, 0x30),
        (0xfd, 0xe7, 0x25),
    ];
    let t = f.clamp(0.0, 1.0) * 0.88 * (STOPS.len() - 1) as f64;
    let i = (t.floor() as usize).min(STOPS.len() - 2);
    let u = t - i as f64;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    let mix = |p: u8, q: u8| (p as f64 + (q as f64 - p as f64) * u).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Draws a [`RouteMap`].
pub fn route_map(c: &RouteMap<'_>) -> Result<Svg, ReportError> {
    check_lengths(c.title, "longitude", c.lat_deg, c.lon_deg)?;
    check_lengths(c.title, "speed", c.lat_deg, c.speed_kmh)?;
    let pts = moving_points(c);
    let no_data = || ReportError::NoData {
        chart: c.title.to_string(),
    };
    let first = *pts.first().ok_or_else(no_data)?;
    let (lat0, lon0) = (first.0, first.1);
    let xy: Vec<(f64, f64, f64)> = pts
        .iter()
        .map(|&(la, lo, v)| {
            let (x, y) = local_km(la, lo, lat0, lon0);
            (x, y, v)
        })
        .collect();
    let (x_lo, x_hi) = finite_range(xy.iter().map(|p| p.0)).ok_or_else(no_data)?;
    let (y_lo, y_hi) = finite_range(xy.iter().map(|p| p.1)).ok_or_else(no_data)?;
    let (_, v_max) = finite_range(xy.iter().map(|p| p.2)).ok_or_else(no_data)?;
    let v_max = v_max.max(1.0);

    // Equal km per pixel on both axes: widen the shorter side around its centre.
    let colorbar_px = 110.0;
    let plot_w = c.size.0 as f64 - 10.0 - 78.0 - 28.0 - colorbar_px;
    let header = 12.0 + 19.0 + 10.0 + 24.0;
    let plot_h = c.size.1 as f64 - header - 8.0 - 6.0 - 50.0;
    let span = ((x_hi - x_lo) / plot_w)
        .max((y_hi - y_lo) / plot_h)
        .max(1e-6)
        * 1.08;
    let (cx, cy) = ((x_lo + x_hi) / 2.0, (y_lo + y_hi) / 2.0);
    let x_range = (cx - span * plot_w / 2.0, cx + span * plot_w / 2.0);
    let y_range = (cy - span * plot_h / 2.0, cy + span * plot_h / 2.0);

    let legend = [
        LegendEntry {
            label: "start".to_string(),
            color: RGBColor(0x1b, 0x9e, 0x77).to_rgba(),
            key: Key::Dot,
        },
        LegendEntry {
            label: "end".to_string(),
            color: INK.to_rgba(),
            key: Key::Outline,
        },
    ];
    render(c.title, c.size, &legend, |area| {
        let (map_area, bar_area) = area.split_horizontally(c.size.0 - colorbar_px as u32);
        let mut chart = ChartBuilder::on(&map_area)
            .margin_left(10)
            .margin_right(28)
            .margin_top(8)
            .margin_bottom(6)
            .x_label_area_size(50)
            .y_label_area_size(78)
            .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)?;
        chart.plotting_area().fill(&RGBColor(0xf4, 0xf1, 0xea))?;
        chart
            .configure_mesh()
            .x_desc("east (km)")
            .y_desc("north (km)")
            .axis_desc_style(text_style(LABEL_PX, INK))
            .label_style(text_style(TICK_PX, MUTED))
            .bold_line_style(WHITE.stroke_width(2))
            .light_line_style(RGBColor(0xfa, 0xf8, 0xf4))
            .max_light_lines(1)
            .axis_style(MUTED)
            .x_labels(10)
            .y_labels(8)
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .draw()?;
        // Casing under the coloured line, as road maps do, so pale colours keep an edge.
        let all: Vec<(f64, f64)> = xy.iter().map(|p| (p.0, p.1)).collect();
        chart.draw_series(LineSeries::new(
            all.iter().copied(),
            RGBColor(0xd6, 0xd0, 0xc4).stroke_width(6),
        ))?;
        let step_of = |v: f64| (((v / v_max) * STEPS as f64) as usize).min(STEPS - 1);
        let mut i = 0;
        while i + 1 < xy.len() {
            let s = step_of((xy[i].2 + xy[i + 1].2) / 2.0);
            let mut run = vec![(xy[i].0, xy[i].1)];
            while i + 1 < xy.len() && step_of((xy[i].2 + xy[i + 1].2) / 2.0) == s {
                run.push((xy[i + 1].0, xy[i + 1].1));
                i += 1;
            }
            let color = speed_color((s as f64 + 0.5) / STEPS as f64);
            chart.draw_series(LineSeries::new(run, color.stroke_width(4)))?;
        }
        let last = *xy.last().unwrap_or(&first);
        chart.plotting_area().draw(
            &(EmptyElement::at((last.0, last.1))
                + Rectangle::new([(-6, -6), (6, 6)], WHITE.filled())
                + Rectangle::new([(-6, -6), (6, 6)], INK.stroke_width(2))),
        )?;
        chart.plotting_area().draw(
            &(EmptyElement::at((0.0, 0.0))
                + Circle::new((0, 0), 7, RGBColor(0x1b, 0x9e, 0x77).filled())
                + Circle::new((0, 0), 7, WHITE.stroke_width(2))),
        )?;

        color_bar(&bar_area, v_max)
    })
}

/// The route's points with a position and speed (latitude, longitude, km/h). A standing
/// receiver's fixes wander by metres and would draw stars at every stop: the line keeps the
/// points where the vehicle moves, and the ends.
fn moving_points(c: &RouteMap<'_>) -> Vec<(f64, f64, f64)> {
    let pts: Vec<(f64, f64, f64)> = c
        .lat_deg
        .iter()
        .zip(c.lon_deg)
        .zip(c.speed_kmh)
        .filter(|((la, lo), v)| {
            la.is_finite() && lo.is_finite() && v.is_finite() && la.abs() <= 90.0
        })
        .map(|((&la, &lo), &v)| (la, lo, v))
        .collect();
    let last_i = pts.len().saturating_sub(1);
    pts.iter()
        .enumerate()
        .filter(|&(i, p)| i == 0 || i == last_i || p.2 >= STANDING_KMH)
        .map(|(_, p)| *p)
        .collect()
}

/// The colour bar beside the map: speed from 0 (bottom) to `v_max` (top), km/h.
fn color_bar(bar_area: &super::Area<'_>, v_max: f64) -> super::DrawResult {
    let (_, bh) = bar_area.dim_in_pixel();
    let (top, bottom) = (16i32, bh as i32 - 64);
    let x0 = 14i32;
    let n = 64;
    for j in 0..n {
        // One pixel of overlap so no seam shows between the steps.
        let y1 = bottom - (bottom - top) * j / n + 1;
        let y0 = bottom - (bottom - top) * (j + 1) / n;
        bar_area.draw(&Rectangle::new(
            [(x0, y0), (x0 + 18, y1)],
            speed_color((j as f64 + 0.5) / n as f64).filled(),
        ))?;
    }
    bar_area.draw(&Rectangle::new(
        [(x0, top), (x0 + 18, bottom)],
        MUTED.stroke_width(1),
    ))?;
    let step = nice_step(v_max / 4.0);
    let mut v = 0.0;
    while v <= v_max * (1.0 + 1e-9) {
        let y = bottom - ((bottom - top) as f64 * v / v_max).round() as i32;
        bar_area.draw(&PathElement::new(
            vec![(x0 + 18, y), (x0 + 23, y)],
            MUTED.stroke_width(1),
        ))?;
        bar_area.draw(&Text::new(
            tick(v),
            (x0 + 27, y),
            text_style(TICK_PX, MUTED).pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
        v += step;
    }
    bar_area.draw(&Text::new(
        "km/h",
        (x0 + 9, bottom + 22),
        text_style(LABEL_PX, INK).pos(Pos::new(HPos::Center, VPos::Top)),
    ))?;
    Ok(())
}

/// A round tick step (1, 2 or 5 × 10ⁿ) close to `raw`.
fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let m = if f < 1.5 {
        1.0
    } else if f < 3.5 {
        2.0
    } else if f < 7.5 {
        5.0
    } else {
        10.0
    };
    m * mag
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_projection_by_hand() {
        // 1° of latitude = 6371.0088 km × π/180 = 111.1951 km; at 60° N a degree of longitude is
        // half that, 55.5975 km.
        let (x, y) = local_km(61.0, 10.0, 60.0, 9.0);
        assert!((y - 111.1951).abs() < 1e-3, "{y}");
        assert!((x - 55.5975).abs() < 1e-3, "{x}");
        // Across the antimeridian: 0.02° east, not 359.98° west.
        let (x, _) = local_km(0.0, -179.99, 0.0, 179.99);
        assert!((x - 0.02 * 111.1951).abs() < 1e-3, "{x}");
    }

    #[test]
    fn colour_bar_steps_are_round() {
        assert_eq!(nice_step(25.5), 20.0);
        assert_eq!(nice_step(13.0), 10.0);
        assert_eq!(nice_step(4.0), 5.0);
        assert_eq!(nice_step(0.3), 0.2);
    }

    #[test]
    fn colour_map_runs_dark_to_light() {
        let lum = |c: RGBColor| 0.2126 * c.0 as f64 + 0.7152 * c.1 as f64 + 0.0722 * c.2 as f64;
        let mut last = -1.0;
        for i in 0..=20 {
            let l = lum(speed_color(i as f64 / 20.0));
            assert!(l > last, "luminance rises with speed");
            last = l;
        }
    }
}
