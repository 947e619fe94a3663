//! Chart functions on small hand-made data: what they draw, what they refuse.

use drivecycle_report::{
    bar_chart, line_chart, route_map, speed_trace, BarChart, BarSeries, LineChart, ReportError,
    RouteMap, Series, Span, SpeedTrace, Style,
};

fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| t.split_once('>').map(|(_, rest)| rest))
        .filter_map(|rest| {
            rest.split_once("</text>")
                .map(|(s, _)| s.trim().to_string())
        })
        .collect()
}

#[test]
fn a_series_with_more_x_than_y_is_refused() {
    let x = [0.0, 1.0, 2.0];
    let y = [0.0, 1.0];
    let e = line_chart(&LineChart::new("t", "x", "y").series(Series::new("s", &x, &y)))
        .expect_err("lengths differ");
    assert!(
        matches!(
            e,
            ReportError::LengthMismatch {
                x_len: 3,
                y_len: 2,
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("series \"s\" has 3 x values but 2 y values"),
        "{e}"
    );
}

#[test]
fn nothing_to_draw_is_an_error_not_a_blank_picture() {
    let nan = [f64::NAN, f64::NAN];
    let e = line_chart(&LineChart::new("empty", "x", "y").series(Series::new("s", &nan, &nan)))
        .expect_err("no finite point");
    assert!(matches!(e, ReportError::NoData { .. }), "{e}");
    let e = route_map(&RouteMap::new("r", &[], &[], &[])).expect_err("no point");
    assert!(matches!(e, ReportError::NoData { .. }), "{e}");
    let e = bar_chart(&BarChart {
        title: "b",
        value_label: "v",
        categories: vec![],
        series: vec![],
        ref_line: None,
        width_px: 600,
    })
    .expect_err("no bar");
    assert!(matches!(e, ReportError::NoData { .. }), "{e}");
}

#[test]
fn the_legend_names_every_series_and_limit_and_the_axes_their_units() {
    let x = [0.0, 10.0, 20.0];
    let a = [0.0, 150.0, 80.0];
    let b = [0.0, 90.0, 40.0];
    let svg = line_chart(
        &LineChart::new("Torque", "time (s)", "motor torque (N·m)")
            .series(Series::new("gear 1", &x, &b))
            .series(Series::new("gear 2", &x, &a).style(Style::Dashed))
            .ref_line("motor peak torque", 200.0),
    )
    .expect("draws");
    let t = texts(svg.as_str());
    for want in [
        "Torque",
        "gear 1",
        "gear 2",
        "motor peak torque",
        "time (s)",
        "motor torque (N·m)",
    ] {
        assert!(t.iter().any(|s| s == want), "no text {want:?} in {t:?}");
    }
    // The y axis reaches the reference line at 200 and starts at 0 (all values ≥ 0).
    assert!(t.iter().any(|s| s == "200"), "{t:?}");
    assert!(t.iter().any(|s| s == "0"), "{t:?}");
    assert_eq!(svg.size_px(), (960, 400));
    assert!(svg.as_str().starts_with("<svg "));
}

#[test]
fn the_same_data_gives_the_same_bytes() {
    let x: Vec<f64> = (0..500).map(f64::from).collect();
    let y: Vec<f64> = x.iter().map(|v| (v / 17.0).sin() * 40.0).collect();
    let c =
        LineChart::new("sine", "t (s)", "v").series(Series::new("s", &x, &y).style(Style::Area));
    assert_eq!(line_chart(&c).expect("1"), line_chart(&c).expect("2"));
}

#[test]
fn chosen_micro_trips_get_a_bar_each_and_groups_a_legend_entry() {
    let t: Vec<f64> = (0..=300).map(f64::from).collect();
    let v: Vec<f64> = t
        .iter()
        .map(|s| 30.0 * (s / 100.0 * std::f64::consts::PI).sin().abs())
        .collect();
    let spans = [
        Span {
            start_s: 0.0,
            end_s: 100.0,
            group: 0,
            chosen: true,
        },
        Span {
            start_s: 100.0,
            end_s: 200.0,
            group: 1,
            chosen: false,
        },
        Span {
            start_s: 200.0,
            end_s: 300.0,
            group: 1,
            chosen: true,
        },
    ];
    let svg = speed_trace(&SpeedTrace {
        spans: &spans,
        group_labels: &["slow", "fast"],
        ..SpeedTrace::new("trips", &t, &v)
    })
    .expect("draws");
    let s = svg.as_str();
    // The marker bars and the legend key are the only filled ink (#222222) rectangles.
    let bars = s
        .split("<rect")
        .skip(1)
        .filter_map(|r| r.split_once('>').map(|(tag, _)| tag))
        .filter(|tag| tag.contains("fill=\"#222222\""))
        .count();
    assert_eq!(bars, 2 + 1, "two chosen bars and one legend key");
    let t = texts(s);
    for want in ["slow", "fast", "used in the chosen cycle"] {
        assert!(t.iter().any(|x| x == want), "{want:?} missing from {t:?}");
    }
}

#[test]
fn bars_carry_their_notes() {
    let p = [100.0, 100.0];
    let c = [95.0, 110.0];
    let svg = bar_chart(&BarChart {
        title: "cmp",
        value_label: "relative (%)",
        categories: vec!["average speed (km/h)", "idle share (%)"],
        series: vec![
            BarSeries {
                label: "population",
                values: &p,
                notes: vec!["15.5".into(), "20.6".into()],
            },
            BarSeries {
                label: "cycle",
                values: &c,
                notes: vec!["14.7 (5.0 %)".into(), "22.7 (10.0 %)".into()],
            },
        ],
        ref_line: None,
        width_px: 800,
    })
    .expect("draws");
    let t = texts(svg.as_str());
    for want in [
        "average speed (km/h)",
        "idle share (%)",
        "15.5",
        "22.7 (10.0 %)",
        "population",
        "cycle",
    ] {
        assert!(t.iter().any(|x| x == want), "{want:?} missing from {t:?}");
    }
    // Two categories of two bars: 110 px frame + 54 px per category.
    assert_eq!(svg.size_px(), (800, 110 + 2 * 54));
}

#[cfg(feature = "png")]
#[test]
fn png_is_the_svg_at_scale_with_the_series_colour_in_it() {
    let x = [0.0, 1.0, 2.0, 3.0];
    let y = [0.0, 5.0, 2.0, 6.0];
    let svg = line_chart(
        &LineChart::new("p", "x", "y").series(Series::new("s", &x, &y).style(Style::Area)),
    )
    .expect("draws");
    let png = svg.to_png(2.0).expect("rasterises");
    let img = resvg::tiny_skia::Pixmap::decode_png(&png).expect("decodes");
    assert_eq!((img.width(), img.height()), (1920, 800));
    // The area's border is palette colour 0, #4e79a7.
    let blue = img
        .pixels()
        .iter()
        .filter(|p| p.red() == 0x4e && p.green() == 0x79 && p.blue() == 0xa7)
        .count();
    assert!(blue > 200, "{blue} pixels of the series colour");
    // Title text is drawn with the bundled font: dark pixels near the top left.
    let dark_top = (0..60u32)
        .flat_map(|yy| (0..200u32).map(move |xx| (xx, yy)))
        .filter(|&(xx, yy)| img.pixel(xx, yy).is_some_and(|p| p.red() < 100))
        .count();
    assert!(dark_top > 20, "title glyphs: {dark_top} dark pixels");
    assert!(matches!(svg.to_png(0.0), Err(ReportError::Png { .. })));
}

#[test]
fn panels_give_each_series_its_own_plot_on_shared_axes() {
    let x: Vec<f64> = (0..100).map(f64::from).collect();
    let a: Vec<f64> = x.iter().map(|v| v * 0.5).collect();
    let b: Vec<f64> = x.iter().map(|v| v * 2.0).collect();
    let svg = drivecycle_report::line_chart(
        &LineChart::new("Per gear", "time (s)", "torque (N·m)")
            .panels()
            .size(960, 500)
            .series(Series::new("gear 1", &x, &a))
            .series(Series::new("gear 2", &x, &b))
            .ref_line("limit", 150.0),
    )
    .expect("drawn");
    let s = svg.as_str();
    assert!(s.contains("data-panel=\"0\"") && s.contains("data-panel=\"1\""));
    assert!(!s.contains("data-panel=\"2\""));
    // Shared axes: both panels map the same y range (0 … 150 N·m with air) to pixels.
    let maps: Vec<Vec<f64>> = s
        .split("data-map=\"")
        .skip(1)
        .map(|m| {
            m.split('"')
                .next()
                .unwrap_or("")
                .split(' ')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    assert_eq!(maps.len(), 2);
    assert_eq!((maps[0][4], maps[0][5]), (maps[1][4], maps[1][5]));
    assert!(
        maps[0][6] < maps[1][6],
        "the second panel sits under the first"
    );
}

#[test]
fn lines_keep_sub_pixel_positions() {
    // 0 → 1 over 1000 samples on a 300 px tall plot: whole pixels would give ~300 steps.
    let x: Vec<f64> = (0..1000).map(f64::from).collect();
    let y: Vec<f64> = x.iter().map(|v| v / 1000.0).collect();
    let svg = drivecycle_report::line_chart(
        &LineChart::new("Ramp", "time (s)", "share (–)").series(Series::new("ramp", &x, &y)),
    )
    .expect("drawn");
    let line = svg
        .as_str()
        .split("class=\"dc-line\"")
        .nth(1)
        .expect("a line");
    let pts = line
        .split("points=\"")
        .nth(1)
        .expect("points")
        .split('"')
        .next()
        .unwrap_or("");
    let ys: Vec<f64> = pts
        .split(' ')
        .filter_map(|p| p.split(',').nth(1)?.parse().ok())
        .collect();
    assert!(ys.len() > 900);
    // Strictly falling in pixels (SVG y grows downwards), never held for a step.
    assert!(ys.windows(2).all(|w| w[1] < w[0]), "a staircase");
}
