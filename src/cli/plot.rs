//! `ringpack plot`: figures of a `ringpack simulate` output directory, each written as
//! PNG and SVG.
//!
//! The figures are built in two steps: [`build_figures`] turns the files read by
//! [`crate::io::read_output`] into [`Figure`]s (data in engineers' units: crank angle in
//! deg, µm, mrad, bar, mm, N/mm, N·mm/mm, mg), and [`render`] draws a figure with
//! `plotters` onto any backend. Text needs a TrueType font, found at run time
//! ([`find_font`]): `RINGPACK_FONT` if set, else DejaVu Sans or Liberation Sans at their
//! usual Debian paths (package `fonts-dejavu-core`).
//!
//! Files, per ring `ring<i>_<name>_` (prefix of its `timeseries.csv` columns):
//! `lift_twist`, `flank_clearance_film`, `flank_pressure`, `forces`, `moments`,
//! `oil_accumulated`, `groove_film` (the ring in its groove with the oil films at every
//! profile angle), `groove_film_cycles_<angle>deg` (if profiles.csv holds that angle in
//! several cycles); for the pack: `region_pressures`, `region_pressures_log` and, for a
//! run of two or more cycles, `groove_filling`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use clap::Args;
use plotters::coord::ranged1d::{AsRangedCoord, Ranged, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::CliError;
use crate::io::read_output::{read_simulate_output, ProfileCell, SimulateOutput, TimeSeries};

/// Options of `ringpack plot`.
#[derive(Debug, Clone, Args)]
pub struct PlotArgs {
    /// A `ringpack simulate` output directory (timeseries.csv, profiles.csv, summary.json),
    /// or a recording (rosbag2 directory with metadata.yaml, or its .mcap file).
    #[arg(long, value_name = "DIR")]
    pub input: PathBuf,
    /// Directory for the figures (created if missing).
    #[arg(long, value_name = "DIR", default_value = "figures/")]
    pub out: PathBuf,
    /// Cycle to plot, as numbered in the `cycle` column of timeseries.csv (0-based);
    /// default: the last complete cycle.
    #[arg(long, value_name = "N")]
    pub cycle: Option<i64>,
}

/// Image size of every figure, pixels (PNG) or SVG user units.
pub const FIGURE_SIZE: (u32, u32) = (1200, 800);

/// Candidate font files, tried in order after `RINGPACK_FONT`.
pub const FONT_CANDIDATES: [&str; 5] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/liberation/LiberationSans-Regular.ttf",
    "/usr/share/fonts/liberation/LiberationSans-Regular.ttf",
];

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A solid line.
    Line,
    /// A dashed line (reference values).
    Dashed,
    /// A filled area down to zero, with its outline.
    Area,
    /// A closed polygon (the points in order around it), filled, without outline.
    Polygon,
    /// A solid line with a dot at every point (few points, e.g. a study's cases).
    Markers,
}

/// One data series of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points, in the panel's units.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub kind: Kind,
    /// Index into the colour palette.
    pub color: usize,
}

/// One chart: axes, labels and series.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption above the chart.
    pub title: String,
    /// X axis label, with its unit.
    pub x_label: String,
    /// Y axis label, with its unit.
    pub y_label: String,
    /// The data.
    pub series: Vec<Series>,
    /// Logarithmic y axis (non-positive values are dropped).
    pub log_y: bool,
    /// Fixed x range; `None`: the data's.
    pub x_range: Option<(f64, f64)>,
    /// Include y = 0 in the range.
    pub y_zero: bool,
}

/// One figure: a grid of panels, written to `<name>.png` and `<name>.svg`.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// File stem.
    pub name: String,
    /// Title over the whole figure.
    pub title: String,
    /// Panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
}

const CRANK: &str = "crank angle (deg)";
const CYCLE_RANGE: Option<(f64, f64)> = Some((0.0, 720.0));

/// Palette index of black (totals, references).
pub const BLACK_INDEX: usize = 10;

/// Palette index of the ring in the groove pictures (gold).
pub const RING_INDEX: usize = 11;
/// Palette index of the oil film in the groove pictures (green).
pub const OIL_INDEX: usize = 12;
/// Palette index of the piston (groove flanks) in the groove pictures (grey).
pub const PISTON_INDEX: usize = 13;

/// Distinct line colours (Tableau 10), then black, then the groove-picture colours.
const PALETTE: [RGBColor; 14] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
    RGBColor(0, 0, 0),
    RGBColor(240, 200, 40),
    RGBColor(40, 160, 60),
    RGBColor(150, 150, 150),
];

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// The font file to use: `RINGPACK_FONT` if set, else the first of [`FONT_CANDIDATES`]
/// that exists.
pub fn find_font() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("RINGPACK_FONT") {
        return Some(PathBuf::from(p));
    }
    FONT_CANDIDATES
        .iter()
        .map(PathBuf::from)
        .find(|p| p.is_file())
}

/// Load and register the font as `sans-serif` (once per process).
pub fn register_font() -> Result<(), CliError> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        let path = find_font().ok_or_else(|| {
            format!(
                "no font file for the figure text: install fonts-dejavu-core or set \
                 RINGPACK_FONT to a .ttf file (looked for {})",
                FONT_CANDIDATES.join(", ")
            )
        })?;
        let bytes = std::fs::read(&path)
            .map_err(|e| format!("{}: cannot read the font: {e}", path.display()))?;
        let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .map_err(|_| format!("{}: not a usable TrueType font", path.display()))
    })
    .clone()
    .map_err(CliError::Plot)
}

/// Run `ringpack plot`: read the input directory, write every figure as PNG and SVG and
/// print the files written.
pub fn run(args: &PlotArgs) -> Result<(), CliError> {
    // A rosbag2 recording (directory with metadata.yaml, or a .mcap file) or a `simulate`
    // output directory.
    let data = if crate::ros::bag::is_recording(&args.input) {
        crate::ros::bag::read_recording(&args.input)?
    } else if args.input.is_dir() {
        read_simulate_output(&args.input)?
    } else {
        return Err(CliError::Usage(format!(
            "--input {}: not a directory",
            args.input.display()
        )));
    };
    let figures = build_figures(&data, args.cycle)?;
    register_font()?;
    std::fs::create_dir_all(&args.out).map_err(|source| CliError::OutputDir {
        path: args.out.clone(),
        source,
    })?;
    // The list of files goes to stdout; a closed stdout (`ringpack plot ... | head`) stops
    // the listing, not the drawing.
    let mut stdout = std::io::stdout().lock();
    let mut listing = true;
    for f in &figures {
        for path in write_figure(f, &args.out)? {
            if listing {
                use std::io::Write;
                listing = writeln!(stdout, "{}", path.display()).is_ok();
            }
        }
    }
    Ok(())
}

/// Write `fig` as `<out>/<name>.png` and `<out>/<name>.svg`; the paths written.
pub fn write_figure(fig: &Figure, out: &Path) -> Result<Vec<PathBuf>, CliError> {
    let png = out.join(format!("{}.png", fig.name));
    let svg = out.join(format!("{}.svg", fig.name));
    let err = |p: &Path, e: String| CliError::Plot(format!("{}: {e}", p.display()));
    {
        let root = BitMapBackend::new(&png, FIGURE_SIZE).into_drawing_area();
        render(&root, fig, Lines::Segments).map_err(|e| err(&png, e))?;
        root.present().map_err(|e| err(&png, e.to_string()))?;
    }
    {
        let root = SVGBackend::new(&svg, FIGURE_SIZE).into_drawing_area();
        render(&root, fig, Lines::Joined).map_err(|e| err(&svg, e))?;
        root.present().map_err(|e| err(&svg, e.to_string()))?;
    }
    Ok(vec![png, svg])
}

/// How a line series is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lines {
    /// One polyline per series (vector backends: the renderer joins the segments).
    Joined,
    /// One path per segment. plotters' bitmap backend joins a wide polyline with miters
    /// and no miter limit, so a steep spike (a lift or twist transient) is drawn as a
    /// spike to the image edge, across the axes and labels; separate segments have no
    /// joins.
    Segments,
}

/// Draw `fig` onto `root`.
pub fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    lines: Lines,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    // about 0.5 em per character: shrink long titles to the width
    let chars = fig.title.chars().count().max(1) as f64;
    let size = (2.0 * f64::from(root.dim_in_pixel().0) / chars).clamp(12.0, 26.0);
    let body = root
        .titled(&fig.title, ("sans-serif", size))
        .map_err(|e| e.to_string())?;
    let cols = fig.columns.max(1);
    let rows = fig.panels.len().div_ceil(cols).max(1);
    let areas = body.split_evenly((rows, cols));
    for (area, panel) in areas.iter().zip(&fig.panels) {
        draw_panel(area, panel, lines)?;
    }
    Ok(())
}

/// The data range of the panel, padded; (x0, x1, y0, y1).
fn ranges(p: &Panel) -> (f64, f64, f64, f64) {
    let pts = p
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite() && (!p.log_y || *y > 0.0));
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, if p.log_y { 1.0 } else { 0.0 }, 1.0);
    }
    if let Some((a, b)) = p.x_range {
        (x0, x1) = (a, b);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if p.log_y {
        let (lo, hi) = (y0.log10(), y1.log10().max(y0.log10() + 0.5));
        let pad = 0.05 * (hi - lo);
        return (x0, x1, 10f64.powf(lo - pad), 10f64.powf(hi + pad));
    }
    if p.y_zero {
        y0 = y0.min(0.0);
        y1 = y1.max(0.0);
    }
    if y1 - y0 <= 1e-12 * y0.abs().max(y1.abs()).max(1e-300) {
        let d = y0.abs().max(1e-9) * 0.1;
        (y0, y1) = (y0 - d, y1 + d);
    }
    let pad = 0.06 * (y1 - y0);
    (x0, x1, y0 - pad, y1 + pad)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    lines: Lines,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let (x0, x1, mut y0, mut y1) = ranges(p);
    // plot height: the panel less caption, margins and x labels
    let plot_px = f64::from(area.dim_in_pixel().1) - 100.0;
    // no empty corner for the legend: make room above the data
    if legend_position(p, x0, x1, y0, y1, plot_px).1 > 0 {
        let h = legend_height(p, plot_px);
        if p.log_y {
            y1 = 10f64.powf(y1.log10() + (y1.log10() - y0.log10()) * h / (1.0 - h));
        } else {
            y1 += (y1 - y0) * h / (1.0 - h);
        }
        y0 = y0.min(y1);
    }
    if p.log_y {
        draw_in(
            area,
            p,
            (x0, x1),
            (y0..y1).log_scale(),
            (y0, y1),
            plot_px,
            lines,
        )
    } else {
        draw_in(area, p, (x0, x1), y0..y1, (y0, y1), plot_px, lines)
    }
}

fn draw_in<DB, Y>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    (x0, x1): (f64, f64),
    y: Y,
    (y_lo, y_hi): (f64, f64),
    plot_px: f64,
    lines: Lines,
) -> Result<(), String>
where
    DB: DrawingBackend,
    DB::ErrorType: 'static,
    Y: AsRangedCoord<Value = f64>,
    Y::CoordDescType: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(x0..x1, y)
        .map_err(e)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235));
    let deg = |v: &f64| format!("{v:.0}");
    let decimals = ((y_hi - y_lo) / 10.0).log10().floor();
    let decimals = if decimals.is_finite() {
        (-decimals).clamp(0.0, 6.0) as usize
    } else {
        1
    };
    let y_fmt = move |v: &f64| format!("{v:.decimals$}");
    if !p.log_y {
        mesh.y_label_formatter(&y_fmt);
    }
    if p.x_range == CYCLE_RANGE {
        mesh.x_labels(9).x_label_formatter(&deg);
    }
    mesh.draw().map_err(e)?;
    let area_base = if p.log_y { y_lo } else { 0.0 };
    let keep = |&&(x, y): &&(f64, f64)| x.is_finite() && y.is_finite() && (!p.log_y || y > 0.0);
    for s in &p.series {
        let c = color(s.color);
        let pts: Vec<(f64, f64)> = s.points.iter().filter(keep).copied().collect();
        let anno = match s.kind {
            Kind::Line if lines == Lines::Segments => chart
                .draw_series(
                    pts.windows(2)
                        .map(|w| PathElement::new(vec![w[0], w[1]], c.stroke_width(2))),
                )
                .map_err(e)?,
            Kind::Line => chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))
                .map_err(e)?,
            Kind::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, 8, 6, c.stroke_width(2)))
                .map_err(e)?,
            Kind::Area => chart
                .draw_series(AreaSeries::new(pts, area_base, c.mix(0.35)).border_style(c))
                .map_err(e)?,
            Kind::Polygon => chart
                .draw_series(std::iter::once(Polygon::new(pts, c.mix(0.75).filled())))
                .map_err(e)?,
            Kind::Markers => chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)).point_size(4))
                .map_err(e)?,
        };
        if !s.label.is_empty() {
            let kind = s.kind;
            anno.label(s.label.as_str()).legend(move |(x, y)| {
                if matches!(kind, Kind::Area | Kind::Polygon) {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], c.mix(0.5).filled()).into_dyn()
                } else {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)).into_dyn()
                }
            });
        }
    }
    if p.series.iter().any(|s| !s.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(legend_position(p, x0, x1, y_lo, y_hi, plot_px).0)
            .background_style(WHITE.mix(0.8))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

/// The legend corner with the fewest data points under it, and their number (the legend box is taken as
/// 30 % of the width and 6 % of the height per entry).
fn legend_position(
    p: &Panel,
    x0: f64,
    x1: f64,
    y0: f64,
    y1: f64,
    plot_px: f64,
) -> (SeriesLabelPosition, usize) {
    let h = legend_height(p, plot_px);
    let w = 0.3;
    let norm_y = |y: f64| {
        if p.log_y {
            (y.max(y0).log10() - y0.log10()) / (y1.log10() - y0.log10())
        } else {
            (y - y0) / (y1 - y0)
        }
    };
    let corners = [
        (SeriesLabelPosition::UpperRight, 1.0 - w, 1.0, 1.0 - h, 1.0),
        (SeriesLabelPosition::UpperLeft, 0.0, w, 1.0 - h, 1.0),
        (SeriesLabelPosition::LowerRight, 1.0 - w, 1.0, 0.0, h),
        (SeriesLabelPosition::LowerLeft, 0.0, w, 0.0, h),
        (
            SeriesLabelPosition::MiddleRight,
            1.0 - w,
            1.0,
            0.5 - h / 2.0,
            0.5 + h / 2.0,
        ),
    ];
    let mut best = (usize::MAX, 0);
    for (k, &(_, a, b, c, d)) in corners.iter().enumerate() {
        let n = p
            .series
            .iter()
            .flat_map(|s| s.points.windows(2))
            .flat_map(|w| {
                // points along each segment, so that sparse lines count too
                (0..8).map(move |k| {
                    let t = k as f64 / 8.0;
                    (
                        w[0].0 + t * (w[1].0 - w[0].0),
                        w[0].1 + t * (w[1].1 - w[0].1),
                    )
                })
            })
            .filter(|&(x, y)| {
                let (u, v) = ((x - x0) / (x1 - x0), norm_y(y));
                u >= a && u <= b && v >= c && v <= d
            })
            .count();
        if n < best.0 {
            best = (n, k);
        }
    }
    (corners[best.1].0.clone(), best.0)
}

/// Height of the legend box as a fraction of the plot height
/// (about 18 px per entry and 12 px of frame, in a plot `plot_px` high).
fn legend_height(p: &Panel, plot_px: f64) -> f64 {
    let entries = p.series.iter().filter(|s| !s.label.is_empty()).count() as f64;
    ((18.0 * entries + 12.0) / plot_px.max(1.0)).min(0.6)
}

/// Rows of cycle `cycle`, or of the last complete cycle (the last one with at least 90 %
/// of the rows of the fullest cycle: the end sample of a run starts a cycle of its own).
fn pick_cycle(ts: &TimeSeries, cycle: Option<i64>) -> Result<(i64, Vec<usize>), CliError> {
    let cycles = ts.cycles()?;
    let rows: Vec<(i64, Vec<usize>)> = cycles
        .iter()
        .map(|&c| ts.cycle_rows(c).map(|r| (c, r)))
        .collect::<Result<_, _>>()?;
    match cycle {
        Some(n) => rows.into_iter().find(|(c, _)| *c == n).ok_or_else(|| {
            CliError::Usage(format!(
                "--cycle {n}: not in {} (cycles there: {:?})",
                ts.path.display(),
                cycles
            ))
        }),
        None => {
            let full = rows.iter().map(|(_, r)| r.len()).max().unwrap_or(0);
            rows.into_iter()
                .rev()
                .find(|(_, r)| r.len() * 10 >= full * 9)
                .ok_or_else(|| CliError::Usage(format!("{}: no rows", ts.path.display())))
        }
    }
}

/// A time-series helper: columns of the chosen rows against the cycle angle.
struct Cycle<'a> {
    ts: &'a TimeSeries,
    rows: Vec<usize>,
    angle: &'a [f64],
}

impl Cycle<'_> {
    /// `(cycle angle, scale * column)` for the chosen rows.
    fn points(&self, column: &str, scale: f64) -> Result<Vec<(f64, f64)>, CliError> {
        let v = self.ts.column(column)?;
        Ok(self
            .rows
            .iter()
            .map(|&i| (self.angle[i], scale * v[i]))
            .collect())
    }

    fn series(
        &self,
        column: &str,
        scale: f64,
        label: &str,
        kind: Kind,
        color: usize,
    ) -> Result<Series, CliError> {
        Ok(Series {
            label: label.to_string(),
            points: self.points(column, scale)?,
            kind,
            color,
        })
    }
}

fn crank_panel(title: &str, y_label: &str, series: Vec<Series>) -> Panel {
    Panel {
        title: title.to_string(),
        x_label: CRANK.to_string(),
        y_label: y_label.to_string(),
        series,
        log_y: false,
        x_range: CYCLE_RANGE,
        y_zero: false,
    }
}

/// Every figure of `data` for cycle `cycle` (default: the last complete one).
pub fn build_figures(data: &SimulateOutput, cycle: Option<i64>) -> Result<Vec<Figure>, CliError> {
    let ts = &data.timeseries;
    let (n, rows) = pick_cycle(ts, cycle)?;
    let cy = Cycle {
        ts,
        rows,
        angle: ts.column("cycle_angle_deg")?,
    };
    let tag = format!(
        "cycle {n} (0-based), {:.0} rpm",
        data.summary.engine_speed_rpm
    );
    let mut figs = Vec::new();
    let rings = ts.rings();
    if rings.is_empty() {
        return Err(CliError::Plot(format!(
            "{}: no ring columns (ring<i>_<name>_lift_m)",
            ts.path.display()
        )));
    }
    for (prefix, name) in &rings {
        let col = |s: &str| format!("{prefix}{s}");
        let ring_title = |what: &str| format!("{name} ring: {what} — {tag}");

        // 1. lift and twist
        let lower = cy.points(&col("mid_clearance_lower_m"), 1e6)?;
        let upper = cy.points(&col("mid_clearance_upper_m"), 1e6)?;
        let axial = lower
            .iter()
            .zip(&upper)
            .map(|(a, b)| a.1 + b.1)
            .sum::<f64>()
            / lower.len().max(1) as f64;
        let reference = vec![(0.0, axial), (720.0, axial)];
        figs.push(Figure {
            name: col("lift_twist"),
            title: ring_title("lift and twist"),
            columns: 1,
            panels: vec![
                Panel {
                    y_zero: true,
                    ..crank_panel(
                        "lift (ring mid-width above the nominal lower flank) and the \
                         lower-flank clearance at mid-flank",
                        "lift, clearance (µm)",
                        vec![
                            cy.series(&col("lift_m"), 1e6, "lift", Kind::Line, 0)?,
                            Series {
                                label: "lower-flank clearance at mid-flank".into(),
                                points: lower,
                                kind: Kind::Dashed,
                                color: 3,
                            },
                            Series {
                                label: format!(
                                    "axial clearance (upper + lower, mid-flank) {axial:.1} µm"
                                ),
                                points: reference,
                                kind: Kind::Dashed,
                                color: 7,
                            },
                        ],
                    )
                },
                crank_panel(
                    "twist (positive: OD edge up)",
                    "twist (mrad)",
                    vec![cy.series(&col("twist_rad"), 1e3, "twist", Kind::Line, 3)?],
                ),
            ],
        });

        // 2. clearance and oil film at the four flank ends
        let ends = [
            ("tod", "TOD (upper flank, OD)"),
            ("tid", "TID (upper flank, ID)"),
            ("bid", "BID (lower flank, ID)"),
            ("bod", "BOD (lower flank, OD)"),
        ];
        let mut panels = Vec::new();
        for (e, what) in ends {
            panels.push(Panel {
                y_zero: true,
                ..crank_panel(
                    what,
                    "thickness (µm)",
                    vec![
                        cy.series(
                            &col(&format!("oil_film_{e}_m")),
                            1e6,
                            "oil film",
                            Kind::Area,
                            0,
                        )?,
                        cy.series(
                            &col(&format!("clearance_{e}_m")),
                            1e6,
                            "clearance",
                            Kind::Line,
                            3,
                        )?,
                    ],
                )
            });
        }
        figs.push(Figure {
            name: col("flank_clearance_film"),
            title: ring_title("clearance and oil film at the flank ends"),
            columns: 2,
            panels,
        });

        // 3. flank pressure profiles
        figs.push(profile_figure(
            &data.profiles,
            name,
            n,
            &col("flank_pressure"),
            &tag,
        ));

        // 3b. the ring in its groove: oil films and gas channels at the profile angles
        figs.extend(groove_film_figure(ts, &data.profiles, name, prefix, n)?);
        figs.extend(groove_film_by_cycle_figures(
            ts,
            &data.profiles,
            name,
            prefix,
        )?);

        // 4. force and moment balance
        let forces = [
            ("force_gas_upper", "gas, upper flank"),
            ("force_gas_lower", "gas, lower flank"),
            ("force_asperity_upper", "asperity, upper"),
            ("force_asperity_lower", "asperity, lower"),
            ("force_corner_upper", "corner, upper"),
            ("force_corner_lower", "corner, lower"),
            ("force_friction", "friction"),
            ("force_inertia", "inertia"),
            ("force_total", "total"),
        ];
        let moments = [
            ("moment_gas_upper", "gas, upper flank"),
            ("moment_gas_lower", "gas, lower flank"),
            ("moment_asperity_upper", "asperity, upper"),
            ("moment_asperity_lower", "asperity, lower"),
            ("moment_corner", "corner"),
            ("moment_friction", "friction"),
            ("moment_face", "running face"),
            ("moment_torsion", "torsion"),
            ("moment_total", "total"),
        ];
        // N/m -> N/mm; N m/m -> N mm/mm is a factor 1
        for (file, what, unit, scale, terms) in [
            (
                "forces",
                "axial force balance",
                "force (N/mm)",
                1e-3,
                &forces,
            ),
            (
                "moments",
                "moment balance",
                "moment (N·mm/mm)",
                1.0,
                &moments,
            ),
        ] {
            let series = terms
                .iter()
                .enumerate()
                .map(|(k, (c, label))| {
                    let kind = if c.ends_with("total") {
                        Kind::Dashed
                    } else {
                        Kind::Line
                    };
                    cy.series(
                        &col(c),
                        scale,
                        label,
                        kind,
                        if kind == Kind::Dashed { BLACK_INDEX } else { k },
                    )
                })
                .collect::<Result<Vec<_>, _>>()?;
            figs.push(Figure {
                name: col(file),
                title: ring_title(what),
                columns: 1,
                panels: vec![crank_panel("per unit circumference", unit, series)],
            });
        }

        // 6. accumulated oil flow at the reservoirs
        let res = [
            ("tod", "TOD"),
            ("tid", "TID"),
            ("bid", "BID"),
            ("bod", "BOD"),
        ];
        let series = res
            .iter()
            .enumerate()
            .map(|(k, (e, label))| {
                cy.series(
                    &col(&format!("oil_accumulated_{e}_kg")),
                    1e6,
                    label,
                    Kind::Line,
                    k,
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        figs.push(Figure {
            name: col("oil_accumulated"),
            title: ring_title("oil accumulated at the reservoirs"),
            columns: 1,
            panels: vec![Panel {
                y_zero: true,
                ..crank_panel(
                    "into the flank clearances since the cycle start (negative: out)",
                    "accumulated oil (mg)",
                    series,
                )
            }],
        });
    }

    // 5. region pressures
    // the cylinder last, dashed black: groove 1 often follows it and would hide it
    let mut series = Vec::new();
    for (k, r) in ts.regions().iter().enumerate() {
        series.push(cy.series(&format!("{r}_pressure_pa"), 1e-5, r, Kind::Line, k)?);
    }
    series.push(cy.series(
        "cylinder_pressure_pa",
        1e-5,
        "cylinder",
        Kind::Dashed,
        BLACK_INDEX,
    )?);
    for log in [false, true] {
        figs.push(Figure {
            name: if log {
                "region_pressures_log".into()
            } else {
                "region_pressures".into()
            },
            title: format!(
                "Region pressures — {tag}, blowby {:.2} L/min",
                data.summary.blowby_l_per_min
            ),
            columns: 1,
            panels: vec![Panel {
                log_y: log,
                y_zero: !log,
                ..crank_panel(
                    "cylinder and every groove and land",
                    "pressure (bar)",
                    series.clone(),
                )
            }],
        });
    }
    // 7. groove filling over the run
    figs.extend(groove_filling_figure(ts)?);
    Ok(figs)
}

/// Pressure along each flank of ring `ring` at every profile angle of cycle `cycle` (or,
/// if that cycle has none, of the cycle that has profiles); at most [`MAX_PROFILE_ANGLES`]
/// of them, spread over the cycle.
fn profile_figure(cells: &[ProfileCell], ring: &str, cycle: i64, name: &str, tag: &str) -> Figure {
    let mine: Vec<&ProfileCell> = cells.iter().filter(|c| c.ring == ring).collect();
    let use_cycle = if mine.iter().any(|c| c.cycle == cycle) {
        Some(cycle)
    } else {
        mine.iter().map(|c| c.cycle).max()
    };
    let mut title = format!("{ring} ring: flank pressure — {tag}");
    if let Some(c) = use_cycle.filter(|&c| c != cycle) {
        title = format!("{ring} ring: flank pressure — profiles of cycle {c} (0-based)");
    }
    let mut panels = Vec::new();
    for (flank, what) in [("upper", "upper flank"), ("lower", "lower flank")] {
        // angle (in 1e-6 deg, to sort and group) -> points
        let mut by_angle: BTreeMap<i64, Vec<(usize, f64, f64)>> = BTreeMap::new();
        for c in mine
            .iter()
            .filter(|c| Some(c.cycle) == use_cycle && c.flank == flank)
        {
            by_angle
                .entry((c.cycle_angle_deg * 1e6).round() as i64)
                .or_default()
                .push((c.cell, c.x_m * 1e3, c.pressure_pa * 1e-5));
        }
        let angles: Vec<_> = by_angle.into_iter().collect();
        let series = spread(&angles, MAX_PROFILE_ANGLES)
            .into_iter()
            .enumerate()
            .map(|(k, (a, mut pts))| {
                pts.sort_by_key(|p| p.0);
                Series {
                    label: format!("{} deg", a as f64 * 1e-6),
                    points: pts.into_iter().map(|(_, x, p)| (x, p)).collect(),
                    kind: Kind::Line,
                    color: k,
                }
            })
            .collect::<Vec<_>>();
        let empty = series.is_empty();
        panels.push(Panel {
            title: if empty {
                format!("{what}: no profiles in profiles.csv")
            } else {
                format!("{what} (ID at left, OD at right)")
            },
            x_label: "radial position from the ring mid-width (mm)".into(),
            y_label: "pressure (bar)".into(),
            series,
            log_y: false,
            x_range: None,
            y_zero: true,
        });
    }
    Figure {
        name: name.to_string(),
        title,
        panels,
        columns: 1,
    }
}

/// The cells of `ring` at one sample (`cycle`, cycle angle within 1e-6 deg), by flank,
/// each sorted from the ID (cell 0) to the OD: (upper, lower).
pub fn flank_cells_at<'a>(
    cells: &'a [ProfileCell],
    ring: &str,
    cycle: i64,
    cycle_angle_deg: f64,
) -> (Vec<&'a ProfileCell>, Vec<&'a ProfileCell>) {
    let pick = |flank: &str| {
        let mut v: Vec<&ProfileCell> = cells
            .iter()
            .filter(|c| {
                c.ring == ring
                    && c.cycle == cycle
                    && c.flank == flank
                    && (c.cycle_angle_deg - cycle_angle_deg).abs() < 1e-6
            })
            .collect();
        v.sort_by_key(|c| c.cell);
        v
    };
    (pick("upper"), pick("lower"))
}

/// The largest axial clearance (upper + lower at the same cell; one flank if the other
/// has no cells) of the given samples, µm; the height the ring is drawn with in [`groove_panel`] is derived from it.
pub fn max_axial_clearance_um(samples: &[(Vec<&ProfileCell>, Vec<&ProfileCell>)]) -> f64 {
    let h = |c: Option<&&ProfileCell>| c.map_or(0.0, |c| c.clearance_m);
    samples
        .iter()
        .flat_map(|(up, lo)| {
            (0..up.len().max(lo.len())).map(|j| (h(up.get(j)) + h(lo.get(j))) * 1e6)
        })
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max)
}

/// A closed polygon between a lower and an upper curve over the same x values.
fn band(x: &[f64], lower: &[f64], upper: &[f64]) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = x.iter().copied().zip(lower.iter().copied()).collect();
    v.extend(x.iter().copied().zip(upper.iter().copied()).rev());
    v
}

/// One picture of a ring in its groove (thesis Fig. 3-20 ... 3-57): radial position (mm,
/// from the ring mid-width, ID left) against axial position (µm, 0 at the groove's lower
/// flank at mid-width). The ring's lower flank is at `lift_um + twist_rad * x` (lift and
/// twist applied); the ring is drawn `ring_drawn_um` high (not to scale); each groove
/// flank lies its clearance (profiles.csv) away from the ring flank, so cuts, keystone
/// and tilt show as the groove's shape. The oil film of each flank is drawn on the
/// groove flank (green), the rest of the clearance is the gas channel (white); ring
/// gold, piston grey. An empty `upper` or `lower` leaves that flank out (a picture of
/// one flank, as the thesis draws them). `None` if both are empty.
pub fn groove_panel(
    upper: &[&ProfileCell],
    lower: &[&ProfileCell],
    (lift_um, twist_rad): (f64, f64),
    ring_drawn_um: f64,
    title: String,
) -> Option<Panel> {
    if upper.is_empty() && lower.is_empty() {
        return None;
    }
    let xs = |c: &[&ProfileCell]| c.iter().map(|c| c.x_m * 1e3).collect::<Vec<f64>>();
    let (xu, xl) = (xs(upper), xs(lower));
    // the ring's lower flank is drawn over the lower grid, its upper over the upper one
    let (x_ring_lo, x_ring_up) = (
        if xl.is_empty() { &xu } else { &xl },
        if xu.is_empty() { &xl } else { &xu },
    );
    // ring flanks, µm (x in mm: twist [rad] * x [mm] * 1e3 = µm)
    let ring_low = |x: f64| lift_um + twist_rad * x * 1e3;
    let rl: Vec<f64> = x_ring_lo.iter().map(|&x| ring_low(x)).collect();
    let ru: Vec<f64> = x_ring_up
        .iter()
        .map(|&x| ring_low(x) + ring_drawn_um)
        .collect();
    let um = |v: f64| v * 1e6;
    // lower groove flank and the film on it
    let gl: Vec<f64> = lower
        .iter()
        .zip(&rl)
        .map(|(c, r)| r - um(c.clearance_m))
        .collect();
    let fl: Vec<f64> = lower
        .iter()
        .zip(&gl)
        .map(|(c, g)| g + um(c.oil_film_m).clamp(0.0, um(c.clearance_m)))
        .collect();
    // upper groove flank and the film hanging from it
    let gu: Vec<f64> = upper
        .iter()
        .zip(&ru)
        .map(|(c, r)| r + um(c.clearance_m))
        .collect();
    let fu: Vec<f64> = upper
        .iter()
        .zip(&gu)
        .map(|(c, g)| g - um(c.oil_film_m).clamp(0.0, um(c.clearance_m)))
        .collect();
    let lo = gl.iter().chain(&rl).copied().fold(f64::MAX, f64::min);
    let hi = gu.iter().chain(&ru).copied().fold(f64::MIN, f64::max);
    let metal = 0.12 * (hi - lo).max(1.0);
    let poly = |points: Vec<(f64, f64)>, color: usize| Series {
        label: String::new(),
        points,
        kind: Kind::Polygon,
        color,
    };
    let mut ring: Vec<(f64, f64)> = x_ring_lo.iter().copied().zip(rl.iter().copied()).collect();
    ring.extend(x_ring_up.iter().copied().zip(ru.iter().copied()).rev());
    let mut series = Vec::new();
    if !lower.is_empty() {
        series.push(poly(
            band(&xl, &vec![lo - metal; xl.len()], &gl),
            PISTON_INDEX,
        ));
        series.push(poly(band(&xl, &gl, &fl), OIL_INDEX));
    }
    series.push(poly(ring, RING_INDEX));
    if !upper.is_empty() {
        series.push(poly(band(&xu, &fu, &gu), OIL_INDEX));
        series.push(poly(
            band(&xu, &gu, &vec![hi + metal; xu.len()]),
            PISTON_INDEX,
        ));
    }
    Some(Panel {
        title,
        x_label: "radial position from the ring mid-width (mm), ID left".into(),
        y_label: "axial (µm)".into(),
        series,
        log_y: false,
        x_range: None,
        y_zero: false,
    })
}

/// Lift (µm) and twist (rad) of the ring with column prefix `prefix` at the unwrapped
/// crank angle `crank_angle_deg`, interpolated linearly between time-series rows.
pub fn ring_motion_at(
    ts: &TimeSeries,
    prefix: &str,
    crank_angle_deg: f64,
) -> Result<(f64, f64), CliError> {
    let a = ts.column("crank_angle_deg")?;
    let z = ts.column(&format!("{prefix}lift_m"))?;
    let t = ts.column(&format!("{prefix}twist_rad"))?;
    let k = a.partition_point(|&v| v < crank_angle_deg);
    let at = |v: &[f64]| -> f64 {
        if k == 0 {
            v[0]
        } else if k >= a.len() {
            v[a.len() - 1]
        } else {
            let (a0, a1) = (a[k - 1], a[k]);
            let w = if a1 > a0 {
                (crank_angle_deg - a0) / (a1 - a0)
            } else {
                0.0
            };
            v[k - 1] + w * (v[k] - v[k - 1])
        }
    };
    if a.is_empty() {
        return Err(CliError::Plot(format!("{}: no rows", ts.path.display())));
    }
    Ok((at(z) * 1e6, at(t)))
}

/// Approximate factor by which the axial scale of a groove picture is stretched against
/// the radial one, for a panel of `columns` x `rows` in a [`FIGURE_SIZE`] figure showing
/// `x_span_mm` radially and `y_span_um` axially.
pub fn axial_exaggeration(columns: usize, rows: usize, x_span_mm: f64, y_span_um: f64) -> f64 {
    let w = f64::from(FIGURE_SIZE.0) / columns.max(1) as f64 - 110.0;
    let h = (f64::from(FIGURE_SIZE.1) - 40.0) / rows.max(1) as f64 - 100.0;
    // pixels per mm axially over pixels per mm radially
    (h / (y_span_um * 1e-3)) / (w / x_span_mm)
}

/// The axial exaggeration of a figure of groove panels (see [`axial_exaggeration`]).
pub fn figure_exaggeration(panels: &[Panel], columns: usize) -> f64 {
    let rows = panels.len().div_ceil(columns.max(1)).max(1);
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (x, y) in panels
        .iter()
        .flat_map(|p| p.series.iter())
        .flat_map(|s| s.points.iter())
    {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    if x1 <= x0 || y1 <= y0 {
        return f64::NAN;
    }
    axial_exaggeration(columns, rows, x1 - x0, (y1 - y0) * 1.12)
}

/// Title suffix of the groove pictures: colours and the scales.
pub fn groove_picture_note(ring_drawn_um: f64, exaggeration: f64) -> String {
    format!(
        "axial ×{exaggeration:.0}; ring drawn {ring_drawn_um:.0} µm high, not to scale; gold ring, green oil, white gas"
    )
}

/// One groove picture to draw: the run's time series and profiles, the sample
/// (cycle, cycle angle in deg) and the panel title.
#[derive(Debug, Clone, Copy)]
pub struct GrooveSample<'a> {
    /// The run's time series (for lift and twist).
    pub timeseries: &'a TimeSeries,
    /// The run's profiles.
    pub profiles: &'a [ProfileCell],
    /// Cycle (0-based).
    pub cycle: i64,
    /// Angle within the cycle, deg.
    pub cycle_angle_deg: f64,
    /// Panel title.
    pub label: &'a str,
}

/// Groove pictures of `ring` (time-series prefix `prefix`) at the given samples (of one
/// run or several), one panel per sample, all with the same drawn ring height; the
/// figure's title is `title` followed by the scales. `None` if no sample has cells.
pub fn groove_figure(
    samples: &[GrooveSample],
    ring: &str,
    prefix: &str,
    flank: Option<&str>,
    name: &str,
    title: &str,
) -> Result<Option<Figure>, CliError> {
    let found: Vec<_> = samples
        .iter()
        .map(|g| {
            let (mut up, mut lo) = flank_cells_at(g.profiles, ring, g.cycle, g.cycle_angle_deg);
            match flank {
                Some("upper") => lo.clear(),
                Some("lower") => up.clear(),
                _ => {}
            }
            (up, lo)
        })
        .collect();
    let drawn = (0.5 * max_axial_clearance_um(&found)).max(5.0);
    let mut panels = Vec::new();
    for (g, (up, lo)) in samples.iter().zip(&found) {
        let Some(first) = lo.first().or(up.first()) else {
            continue;
        };
        let motion = ring_motion_at(g.timeseries, prefix, first.crank_angle_deg)?;
        panels.extend(groove_panel(up, lo, motion, drawn, g.label.to_string()));
    }
    if panels.is_empty() {
        return Ok(None);
    }
    let columns = panel_columns(panels.len());
    let note = groove_picture_note(drawn, figure_exaggeration(&panels, columns));
    Ok(Some(Figure {
        name: name.to_string(),
        title: format!("{title} — {note}"),
        columns,
        panels,
    }))
}

/// The most profile angles a figure shows (curves of `flank_pressure`, panels of
/// `groove_film`), the most cycles of a by-cycle figure and the most by-cycle figures per
/// ring: a simulate run has a few profile angles (`output.profile_crank_angles_deg`) and
/// cycles, a recording a profile every `node.profile_every_n` samples, which unbounded made
/// a figure of 144 unreadable panels and a by-cycle figure for every one of 144 angles.
pub const MAX_PROFILE_ANGLES: usize = 12;

/// At most `max` of `items`, evenly spread over them by index, the first and the last
/// included; all of them if there are no more than `max`.
fn spread<T: Clone>(items: &[T], max: usize) -> Vec<T> {
    let n = items.len();
    if n <= max {
        return items.to_vec();
    }
    if max <= 1 {
        return items.first().cloned().into_iter().collect();
    }
    (0..max)
        .map(|k| items[(k * (n - 1) + (max - 1) / 2) / (max - 1)].clone())
        .collect()
}

/// The profile angles of `ring` in cycle `cycle` of profiles.csv, in 1e-6 deg, sorted; at
/// most [`MAX_PROFILE_ANGLES`] of them, spread over the cycle.
fn profile_angles(cells: &[ProfileCell], ring: &str, cycle: i64) -> Vec<i64> {
    let mut angles: Vec<i64> = cells
        .iter()
        .filter(|c| c.ring == ring && c.cycle == cycle)
        .map(|c| (c.cycle_angle_deg * 1e6).round() as i64)
        .collect();
    angles.sort_unstable();
    angles.dedup();
    spread(&angles, MAX_PROFILE_ANGLES)
}

/// The groove pictures of `ring` at every profile angle of cycle `cycle` (or, if that
/// cycle has none, of the last cycle with profiles), one panel per angle.
fn groove_film_figure(
    ts: &TimeSeries,
    cells: &[ProfileCell],
    ring: &str,
    prefix: &str,
    cycle: i64,
) -> Result<Option<Figure>, CliError> {
    let mine = || cells.iter().filter(|c| c.ring == ring);
    let use_cycle = if mine().any(|c| c.cycle == cycle) {
        cycle
    } else {
        match mine().map(|c| c.cycle).max() {
            Some(c) => c,
            None => return Ok(None),
        }
    };
    let labels: Vec<(f64, String)> = profile_angles(cells, ring, use_cycle)
        .into_iter()
        .map(|a| {
            let deg = a as f64 * 1e-6;
            (deg, format!("{deg} deg"))
        })
        .collect();
    let samples: Vec<GrooveSample> = labels
        .iter()
        .map(|(deg, label)| GrooveSample {
            timeseries: ts,
            profiles: cells,
            cycle: use_cycle,
            cycle_angle_deg: *deg,
            label,
        })
        .collect();
    groove_figure(
        &samples,
        ring,
        prefix,
        None,
        &format!("{prefix}groove_film"),
        &format!("{ring} ring in its groove, cycle {use_cycle} (0-based)"),
    )
}

/// Columns of a grid of `n` panels: 1, 2 or 3.
pub fn panel_columns(n: usize) -> usize {
    match n {
        0..=1 => 1,
        2 | 4 => 2,
        _ => 3,
    }
}

/// For every profile angle found in more than one cycle of profiles.csv: the groove
/// pictures of `ring` at that angle, one panel per cycle (thesis Fig. 4-36: the lower
/// top-ring groove at 363 deg over the cycles of a transient). Named
/// `<prefix>groove_film_cycles_<angle>deg`. At most [`MAX_PROFILE_ANGLES`] angles and
/// cycles per figure, each spread over those there are (the first and the last kept).
fn groove_film_by_cycle_figures(
    ts: &TimeSeries,
    cells: &[ProfileCell],
    ring: &str,
    prefix: &str,
) -> Result<Vec<Figure>, CliError> {
    let mut by_angle: BTreeMap<i64, Vec<i64>> = BTreeMap::new();
    for c in cells.iter().filter(|c| c.ring == ring) {
        by_angle
            .entry((c.cycle_angle_deg * 1e6).round() as i64)
            .or_default()
            .push(c.cycle);
    }
    let repeated: Vec<(i64, Vec<i64>)> = by_angle
        .into_iter()
        .filter_map(|(a, mut cycles)| {
            cycles.sort_unstable();
            cycles.dedup();
            (cycles.len() >= 2).then(|| (a, spread(&cycles, MAX_PROFILE_ANGLES)))
        })
        .collect();
    let mut figs = Vec::new();
    for (a, cycles) in spread(&repeated, MAX_PROFILE_ANGLES) {
        let angle = a as f64 * 1e-6;
        let labels: Vec<String> = cycles
            .iter()
            .map(|&c| format!("cycle {} (1-based)", c + 1))
            .collect();
        let samples: Vec<GrooveSample> = cycles
            .iter()
            .zip(&labels)
            .map(|(&c, label)| GrooveSample {
                timeseries: ts,
                profiles: cells,
                cycle: c,
                cycle_angle_deg: angle,
                label,
            })
            .collect();
        figs.extend(groove_figure(
            &samples,
            ring,
            prefix,
            None,
            &format!("{prefix}groove_film_cycles_{angle:.0}deg"),
            &format!("{ring} ring at {angle} deg, by cycle"),
        )?);
    }
    Ok(figs)
}

/// Groove filling over the whole run (thesis Fig. 4-37, 4-38): each ring's groove oil
/// (% of its groove-back volume, column `groove_oil_fill`) and the oil in its flank
/// clearances (mg, column `flank_oil_kg`; a recording has no such column and gets the first
/// panel only) against the cycle number (crank angle / 720 deg, 0 = start of the run).
/// `None` if the run spans fewer than two whole cycles or has no groove fill (the row
/// that closes a run's last cycle is tagged with the next cycle's number, so the cycle
/// tags alone would count one cycle too many).
fn groove_filling_figure(ts: &TimeSeries) -> Result<Option<Figure>, CliError> {
    let angle = ts.column("crank_angle_deg")?;
    let cycles_spanned = match (angle.first(), angle.last()) {
        (Some(first), Some(last)) => ((last - first) / 720.0).round(),
        _ => 0.0,
    };
    if cycles_spanned < 2.0 {
        return Ok(None);
    }
    let rings = ts.rings();
    let pts = |col: &str, scale: f64| -> Result<Vec<(f64, f64)>, CliError> {
        let v = ts.column(col)?;
        Ok(angle
            .iter()
            .zip(v)
            .map(|(a, v)| (a / 720.0, scale * v))
            .collect())
    };
    let with_flank_oil = rings
        .iter()
        .all(|(prefix, _)| ts.has(&format!("{prefix}flank_oil_kg")));
    let mut fill = Vec::new();
    let mut flank = Vec::new();
    for (k, (prefix, name)) in rings.iter().enumerate() {
        let f = format!("{prefix}groove_oil_fill");
        if !ts.has(&f) {
            return Ok(None);
        }
        fill.push(Series {
            label: name.clone(),
            points: pts(&f, 100.0)?,
            kind: Kind::Line,
            color: k,
        });
        if with_flank_oil {
            flank.push(Series {
                label: name.clone(),
                points: pts(&format!("{prefix}flank_oil_kg"), 1e6)?,
                kind: Kind::Line,
                color: k,
            });
        }
    }
    let panel = |title: &str, y: &str, series| Panel {
        title: title.to_string(),
        x_label: "cycle (crank angle / 720 deg from the start of the run)".into(),
        y_label: y.to_string(),
        series,
        log_y: false,
        x_range: None,
        y_zero: true,
    };
    let mut panels = vec![panel(
        "groove oil (groove back), % of the groove-back volume",
        "groove oil fill (%)",
        fill,
    )];
    if with_flank_oil {
        panels.push(panel(
            "oil in the flank clearances (both flanks)",
            "flank oil (mg)",
            flank,
        ));
    }
    Ok(Some(Figure {
        name: "groove_filling".into(),
        title: format!("Groove oil over {cycles_spanned:.0} cycles (thesis Fig. 4-37, 4-38)"),
        columns: 1,
        panels,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cell(flank: &str, j: usize, x_m: f64, h_m: f64, film_m: f64) -> ProfileCell {
        ProfileCell {
            cycle: 0,
            crank_angle_deg: 90.0,
            cycle_angle_deg: 90.0,
            ring: "top".into(),
            flank: flank.into(),
            cell: j,
            x_m,
            clearance_m: h_m,
            oil_fraction: film_m / h_m,
            oil_film_m: film_m,
            pressure_pa: 1e5,
        }
    }

    /// The y values of polygon `k` at its first and last point of the lower edge.
    fn poly(p: &Panel, k: usize) -> &[(f64, f64)] {
        &p.series[k].points
    }

    #[test]
    fn spread_keeps_the_ends_and_spaces_the_rest_evenly() {
        let v: Vec<i64> = (0..144).map(|k| 5 * k).collect();
        let s = spread(&v, MAX_PROFILE_ANGLES);
        assert_eq!(s.len(), MAX_PROFILE_ANGLES);
        assert_eq!((s[0], s[11]), (0, 715));
        // 143 / 11 = 13 indices apart, i.e. every 65 deg
        assert!(s.windows(2).all(|w| w[1] - w[0] == 65), "{s:?}");
        assert_eq!(spread(&v[..12], 12), v[..12].to_vec());
        assert_eq!(spread(&v[..13], 12).len(), 12);
        assert_eq!(spread(&v, 1), vec![0]);
        assert!(spread(&Vec::<i64>::new(), 12).is_empty());
    }

    #[test]
    fn a_recording_s_many_profiles_give_bounded_figures() {
        // profiles every 5 deg over 20 cycles, as a recording with node.profile_every_n
        let (cycles, per_cycle) = (20_i64, 144_usize);
        let mut cells = Vec::new();
        for c in 0..cycles {
            for k in 0..per_cycle {
                let a = 5.0 * k as f64;
                for flank in ["upper", "lower"] {
                    for j in 0..2 {
                        let mut p = cell(flank, j, (j as f64 - 0.5) * 2e-3, 10e-6, 4e-6);
                        (p.cycle, p.cycle_angle_deg) = (c, a);
                        p.crank_angle_deg = 720.0 * c as f64 + a;
                        cells.push(p);
                    }
                }
            }
        }
        let rows = cycles as usize * per_cycle;
        let ts = TimeSeries::from_columns(
            Path::new("recording"),
            vec![
                (
                    "crank_angle_deg".into(),
                    (0..rows).map(|k| 5.0 * k as f64).collect(),
                ),
                ("ring1_top_lift_m".into(), vec![5e-6; rows]),
                ("ring1_top_twist_rad".into(), vec![0.0; rows]),
            ],
        )
        .expect("time series");
        let fig = groove_film_figure(&ts, &cells, "top", "ring1_top_", 3)
            .expect("figure")
            .expect("some profiles");
        assert_eq!(fig.panels.len(), MAX_PROFILE_ANGLES, "{}", fig.title);
        let by_cycle =
            groove_film_by_cycle_figures(&ts, &cells, "top", "ring1_top_").expect("figures");
        assert_eq!(by_cycle.len(), MAX_PROFILE_ANGLES);
        assert_eq!(by_cycle[0].name, "ring1_top_groove_film_cycles_0deg");
        for f in &by_cycle {
            assert_eq!(f.panels.len(), MAX_PROFILE_ANGLES, "{}", f.name);
        }
        let pressure = profile_figure(&cells, "top", 3, "ring1_top_flank_pressure", "cycle 3");
        for p in &pressure.panels {
            assert_eq!(p.series.len(), MAX_PROFILE_ANGLES, "{}", p.title);
        }
    }

    #[test]
    fn groove_panel_places_groove_film_and_ring() {
        // two cells at x = -1 mm and +1 mm; lower clearance 10 µm, film 4 µm; upper
        // clearance 20 µm, film 5 µm; ring lifted 10 µm, twist 1 mrad (OD up)
        let lower = [
            cell("lower", 0, -1e-3, 9e-6, 4e-6),
            cell("lower", 1, 1e-3, 11e-6, 4e-6),
        ];
        let upper = [
            cell("upper", 0, -1e-3, 20e-6, 5e-6),
            cell("upper", 1, 1e-3, 20e-6, 5e-6),
        ];
        let lo: Vec<&ProfileCell> = lower.iter().collect();
        let up: Vec<&ProfileCell> = upper.iter().collect();
        let p = groove_panel(&up, &lo, (10.0, 1e-3), 50.0, "t".into()).expect("panel");
        assert_eq!(p.series.len(), 5);
        assert!(p.series.iter().all(|s| s.kind == Kind::Polygon));
        let near = |a: f64, b: f64| (a - b).abs() < 1e-9;
        // ring lower flank: 10 + 1e-3 * x[mm] * 1e3 = 9 at -1 mm, 11 at +1 mm
        let ring = poly(&p, 2);
        assert!(near(ring[0].1, 9.0) && near(ring[1].1, 11.0), "{ring:?}");
        // groove lower flank = ring - clearance = 0 at both cells (flat groove)
        let film = poly(&p, 1);
        assert!(near(film[0].1, 0.0) && near(film[1].1, 0.0), "{film:?}");
        // film top at 4 µm (listed in reverse on the way back)
        assert!(near(film[2].1, 4.0) && near(film[3].1, 4.0), "{film:?}");
        // ring top = lower flank + 50; groove upper flank 20 µm above; film hangs 5 µm
        assert!(near(ring[2].1, 61.0) && near(ring[3].1, 59.0), "{ring:?}");
        let up_film = poly(&p, 3);
        assert!(
            near(up_film[0].1, 74.0) && near(up_film[1].1, 76.0),
            "{up_film:?}"
        );
        assert!(
            near(up_film[2].1, 81.0) && near(up_film[3].1, 79.0),
            "{up_film:?}"
        );
        // one flank only: no upper polygons
        let p = groove_panel(&[], &lo, (10.0, 0.0), 50.0, "t".into()).expect("panel");
        assert_eq!(p.series.len(), 3);
        assert!(groove_panel(&[], &[], (0.0, 0.0), 1.0, "t".into()).is_none());
    }

    #[test]
    fn film_is_clamped_to_the_clearance() {
        let lower = [cell("lower", 0, 0.0, 5e-6, 7e-6)];
        let lo: Vec<&ProfileCell> = lower.iter().collect();
        let p = groove_panel(&[], &lo, (5.0, 0.0), 10.0, "t".into()).expect("panel");
        let film = poly(&p, 1);
        assert!((film[1].1 - 5.0).abs() < 1e-9, "{film:?}");
    }

    #[test]
    fn ring_motion_is_interpolated_between_rows() {
        let dir = std::env::temp_dir().join(format!("ringpack_plot_{}", std::process::id()));
        let _ = std::fs::create_dir_all(&dir);
        let path = dir.join("ts.csv");
        let _ = std::fs::write(
            &path,
            "crank_angle_deg,cycle,ring1_top_lift_m,ring1_top_twist_rad\n\
             0,0,1e-6,0.001\n1,0,3e-6,0.003\n",
        );
        let ts = TimeSeries::read(&path).expect("reads");
        let (z, t) = ring_motion_at(&ts, "ring1_top_", 0.25).expect("motion");
        assert!(
            (z - 1.5).abs() < 1e-9 && (t - 0.0015).abs() < 1e-12,
            "{z} {t}"
        );
        let (z, _) = ring_motion_at(&ts, "ring1_top_", 5.0).expect("motion");
        assert!((z - 3.0).abs() < 1e-9);
        assert!(ring_motion_at(&ts, "ring2_x_", 0.5).is_err());
    }

    #[test]
    fn exaggeration_is_the_ratio_of_pixel_scales() {
        // a 1 x 1 grid: plot 1090 x 660 px; 4 mm radially over 100 µm axially:
        // (660 / 0.1) / (1090 / 4) = 24.2
        let e = axial_exaggeration(1, 1, 4.0, 100.0);
        assert!((e - 6600.0 / 272.5).abs() < 1e-9, "{e}");
        assert_eq!(panel_columns(1), 1);
        assert_eq!(panel_columns(4), 2);
        assert_eq!(panel_columns(7), 3);
    }
}
