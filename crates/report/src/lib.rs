//! Charts (SVG, optionally PNG) and a self-contained HTML report for drivecycle results.
//!
//! Chart functions take plain data — slices of `f64` and labelled series — so this crate depends
//! on no other drivecycle crate; the command line maps its results into them.

mod chart;
mod error;
mod font;
pub mod html;
#[cfg(feature = "png")]
mod png;

pub use chart::{
    bar_chart, contour, heat_map, line_chart, palette_hex, route_map, scatter_chart, speed_trace,
    BarChart, BarSeries, HeatMap, HeatPanel, HeatScale, LineChart, RefLine, RouteMap, ScatterChart,
    Series, Span, SpeedTrace, Style, Svg, DEFAULT_SIZE,
};
pub use error::ReportError;
pub use font::{FONT_FAMILY, FONT_TTF};
