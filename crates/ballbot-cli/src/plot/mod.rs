//! `ballbot plot`: a log's coordinates and wheel torques over time, in
//! stacked panels (like the thesis's figures 12 to 19): the ballbot's ball
//! position and body angles, or the cart's axle-centre position and
//! heading, then one torque per wheel; the tilts true and estimated for a
//! controller that read an estimate; and for one that followed a reference,
//! the tracking error over time and the ball's path over the reference's,
//! seen from above.

use std::fmt;
use std::path::Path;

use ballbot_robot::input::describe;
use ballbot_scenario::output::io_message;
use ballbot_scenario::reader::read_log;
use ballbot_scenario::RunError;
use image::codecs::png::PngEncoder;
use image::{ColorType, ImageEncoder};
use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::numbers::unsigned_zero;
use ballbot_scenario::output::prepare;

mod sweep;

/// What `plot` draws: its height (px) and how, on any backend.
trait Figure {
    fn height(&self) -> u32;
    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static;
}

/// A log's panels under its title.
struct LogFigure {
    panels: Vec<Panel>,
    title: String,
}

impl Figure for LogFigure {
    /// 1200 px square for up to four panels, 300 px more for each beyond.
    fn height(&self) -> u32 {
        1200.max(300 * u32::try_from(self.panels.len()).unwrap_or(u32::MAX / 300))
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        draw(root, &self.panels, &self.title)
    }
}

/// Why a plot was not drawn.
pub enum PlotError {
    /// The log is corrupt, truncated or holds nothing to plot, or the
    /// output's format is unknown.
    BadInput(String),
    /// A file could not be read or written.
    Io(String),
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BadInput(m) | Self::Io(m) => f.write_str(m),
        }
    }
}

/// One plotted series: a label and `(t, value)` points.
struct Series {
    label: String,
    points: Vec<(f64, f64)>,
}

/// The series of one panel.
struct Panel {
    title: &'static str,
    unit: &'static str,
    series: Vec<Series>,
    /// Time and value ranges of its axes, from [`Panel::fit_axes`].
    axes: ((f64, f64), (f64, f64)),
    /// The horizontal axis's label: time, or for the view from above `x`.
    across: &'static str,
}

impl Panel {
    fn new(title: &'static str, unit: &'static str, names: &[&str]) -> Self {
        let series = names.iter().map(|n| Series { label: (*n).to_owned(), points: vec![] }).collect();
        Self { title, unit, series, axes: ((0.0, 1.0), (0.0, 1.0)), across: "t (s)" }
    }

    /// The corner of the plot where the legend hides the fewest points:
    /// each corner's box is as wide as a fifth of the time axis and as tall
    /// as the legend's rows; ties go to the upper right, upper left, lower
    /// right, lower left, in that order.
    fn quiet_corner(&self) -> SeriesLabelPosition {
        let ((t0, t1), (y0, y1)) = self.axes;
        let (w, h) = (0.2, (0.08 + 0.1 * self.series.len() as f64).min(0.9));
        let corners = [
            (SeriesLabelPosition::UpperRight, 1.0 - w, 1.0, 1.0 - h, 1.0),
            (SeriesLabelPosition::UpperLeft, 0.0, w, 1.0 - h, 1.0),
            (SeriesLabelPosition::LowerRight, 1.0 - w, 1.0, 0.0, h),
            (SeriesLabelPosition::LowerLeft, 0.0, w, 0.0, h),
        ];
        let hidden = |&(_, ta, tb, ya, yb): &(SeriesLabelPosition, f64, f64, f64, f64)| {
            let points = self.series.iter().flat_map(|s| s.points.iter());
            points
                .filter(|(t, y)| {
                    let (u, v) = ((t - t0) / (t1 - t0), (y - y0) / (y1 - y0));
                    (ta..=tb).contains(&u) && (ya..=yb).contains(&v)
                })
                .count()
        };
        let quietest = corners.iter().min_by_key(|c| hidden(c)).unwrap_or(&corners[0]);
        quietest.0.clone()
    }

    /// Sets the axes to hold every point; `None` when no axis can.
    fn fit_axes(&mut self) -> Option<()> {
        let all = || self.series.iter().flat_map(|s| s.points.iter());
        self.axes = (range(all().map(|p| p.0))?, range(all().map(|p| p.1))?);
        Some(())
    }
}

/// The panels of a model's coordinates `q`: title, unit and the
/// coordinates' names (as the log names its states).
type CoordinatePanels = [(&'static str, &'static str, &'static [&'static str]); 2];

/// The ballbot's (and the thesis model's) panels.
const BALLBOT_PANELS: CoordinatePanels =
    [("ball position", "m", &["x", "y"]), ("body angles", "rad", &["psi_x", "psi_y", "psi_z"])];

/// The cart's panels.
const CART_PANELS: CoordinatePanels =
    [("axle centre position", "m", &["x", "y"]), ("heading", "rad", &["alpha"])];

/// Reads a log with the typed reader: the panels of the model's
/// coordinates, then one of wheel torques, then, for a controller that read
/// an estimate, one of the tilts true and estimated.
fn read(log: &Path) -> Result<Vec<Panel>, PlotError> {
    let unreadable =
        |e: std::io::Error| PlotError::Io(format!("cannot read {}: {}", log.display(), io_message(&e)));
    let bad = |what: String| PlotError::BadInput(format!("{}: {what}", log.display()));
    let meta = std::fs::metadata(log).map_err(unreadable)?;
    if !meta.is_file() {
        return Err(bad(format!("it is {}; expected an MCAP log file", describe(meta.file_type()))));
    }
    let bytes = std::fs::read(log).map_err(unreadable)?;
    let data = read_log(&bytes).map_err(bad)?;
    if data.states.is_empty() {
        return Err(bad("no state messages to plot: expected a log written by `ballbot run`".to_owned()));
    }
    let coordinates = if data.model == "cart" { &CART_PANELS } else { &BALLBOT_PANELS };
    let mut panels = Vec::with_capacity(coordinates.len() + 1);
    for (title, unit, names) in coordinates {
        let mut panel = Panel::new(title, unit, names);
        for s in &mut panel.series {
            let i = data.state_names.iter().position(|n| *n == s.label).ok_or_else(|| {
                bad(format!("corrupt log: its {} states have no `{}`", data.model, s.label))
            })?;
            s.points = data.times.iter().zip(&data.states).map(|(t, x)| (*t, x[i])).collect();
        }
        panels.push(panel);
    }
    // One series per wheel, as many as the log's robot has.
    let wheels = data.applied.first().map_or(0, Vec::len);
    let mut torques = Panel::new("wheel torques", "N m", &[]);
    torques.series = (0..wheels)
        .map(|i| Series {
            label: format!("tau_{}", i + 1),
            points: data.control_times.iter().zip(&data.applied).map(|(t, u)| (*t, u[i])).collect(),
        })
        .collect();
    panels.push(torques);
    // What the controller read, when it read an estimate: the tilts, true
    // and estimated.
    if !data.estimates.is_empty() {
        let mut tilts = Panel::new("tilts, true and estimated", "rad", &[]);
        for name in ["psi_x", "psi_y"] {
            let i = data
                .state_names
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| bad(format!("corrupt log: its {} states have no `{name}`", data.model)))?;
            tilts.series.push(Series {
                label: name.to_owned(),
                points: data.times.iter().zip(&data.states).map(|(t, x)| (*t, x[i])).collect(),
            });
            tilts.series.push(Series {
                label: format!("{name} estimated"),
                points: data.control_times.iter().zip(&data.estimates).map(|(t, x)| (*t, x[i])).collect(),
            });
        }
        panels.push(tilts);
    }
    if !data.references.is_empty() {
        panels.extend(tracking(&data).map_err(bad)?);
    }
    for panel in &mut panels {
        panel.fit_axes().ok_or_else(|| {
            bad(format!("cannot plot: the {} span more than an axis can hold", panel.title))
        })?;
    }
    Ok(panels)
}

/// The tracking error over time (the ball's distance from the reference at
/// each logged state that has one) and the view from above: the ball's path
/// over the reference's.
fn tracking(data: &ballbot_scenario::reader::LogData) -> Result<[Panel; 2], String> {
    let at = |name: &str| {
        data.state_names
            .iter()
            .position(|n| n == name)
            .ok_or(format!("corrupt log: its states have no `{name}`"))
    };
    let (x, y) = (at("x")?, at("y")?);
    let mut error = Panel::new("tracking error", "m", &["distance from the reference"]);
    // A reference with every logged state but the last.
    error.series[0].points = data
        .references
        .iter()
        .zip(&data.states)
        .map(|(r, s)| (r.t, (s[x] - r.position[0]).hypot(s[y] - r.position[1])))
        .collect();
    let mut above = Panel::new("path from above", "y (m)", &["ball", "reference"]);
    above.across = "x (m)";
    above.series[0].points = data.states.iter().map(|s| (s[x], s[y])).collect();
    above.series[1].points = data.references.iter().map(|r| (r.position[0], r.position[1])).collect();
    Ok([error, above])
}

/// The axis range of `values`, padded by 5 % of their span, at least 1e-6
/// and at least 1e-9 of their magnitude: a span far below the values'
/// resolution (1e20 + 1e5) would leave the axis no room for ticks. `None`
/// when no axis can hold them (a span that overflows); (0, 1) for none.
fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        return Some((0.0, 1.0));
    }
    let pad = ((hi - lo) * 0.05).max(1e-6).max(1e-9 * lo.abs().max(hi.abs()));
    let (lo, hi) = (lo - pad, hi + pad);
    (hi - lo).is_finite().then_some((lo, hi))
}

/// A tick label: plotters' own, without the sign of a tick that rounds to
/// zero (`-0.0`).
fn tick(v: &f64) -> String {
    unsigned_zero(RangedCoordf64::format(v))
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, panels: &[Panel], title: &str) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(title, ("sans-serif", 24)).map_err(err)?;
    let colors = [
        RGBColor(31, 119, 180),
        RGBColor(214, 39, 40),
        RGBColor(44, 160, 44),
        RGBColor(148, 103, 189),
        RGBColor(255, 127, 14),
        RGBColor(23, 190, 207),
    ];
    for (area, panel) in root.split_evenly((panels.len(), 1)).iter().zip(panels) {
        let ((t0, t1), (y0, y1)) = panel.axes;
        // Time starts at 0; a position may be anywhere.
        let t0 = if panel.across == "t (s)" { t0.max(0.0) } else { t0 };
        let mut chart = ChartBuilder::on(area)
            .caption(panel.title, ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(panel.across)
            .y_desc(panel.unit)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .draw()
            .map_err(err)?;
        for (s, color) in panel.series.iter().zip(colors.iter().cycle()) {
            let color = *color;
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), color.stroke_width(2)))
                .map_err(err)?
                .label(s.label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(panel.quiet_corner())
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// The image formats `plot` writes, by file extension.
#[derive(Clone, Copy)]
enum Format {
    Svg,
    Png,
}

impl Format {
    const EXTENSIONS: &'static str = ".svg or .png";

    fn of(output: &Path) -> Option<Self> {
        match output.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "svg" => Some(Self::Svg),
            "png" => Some(Self::Png),
            _ => None,
        }
    }
}

/// The image of `figure` in `format`, drawn in memory.
fn render(figure: &impl Figure, format: Format) -> Result<Vec<u8>, String> {
    let height = figure.height();
    const WIDTH: u32 = 1200;
    match format {
        Format::Svg => {
            let mut svg = String::new();
            figure.draw(SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area())?;
            Ok(svg.into_bytes())
        }
        Format::Png => {
            let mut rgb = vec![0u8; WIDTH as usize * height as usize * 3];
            figure.draw(BitMapBackend::with_buffer(&mut rgb, (WIDTH, height)).into_drawing_area())?;
            let mut png = Vec::new();
            PngEncoder::new(&mut png)
                .write_image(&rgb, WIDTH, height, ColorType::Rgb8)
                .map_err(|e| format!("cannot encode the PNG: {e}"))?;
            Ok(png)
        }
    }
}

/// Plots `log` (an MCAP log, or a sweep's Parquet results) to `output`
/// (.svg or .png), creating its folder as `run` creates a log's.
pub fn plot(log: &Path, output: &Path) -> Result<(), PlotError> {
    let Some(format) = Format::of(output) else {
        return Err(PlotError::BadInput(format!(
            "{}: unknown image format: expected a file name ending in {}",
            output.display(),
            Format::EXTENSIONS
        )));
    };
    // One bundled font, so text renders the same everywhere without system fonts.
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| PlotError::Io("the bundled font failed to load".to_owned()))?;
    let title = format!("{}", log.file_stem().map_or_else(|| "log".into(), |s| s.to_string_lossy()));
    let image = if sweep::is_results(log) {
        let figure = sweep::read(log, title)?;
        ready(output, log)?;
        render(&figure, format)
    } else {
        let figure = LogFigure { panels: read(log)?, title };
        ready(output, log)?;
        render(&figure, format)
    }
    .map_err(|e| PlotError::Io(format!("cannot draw {}: {e}", output.display())))?;
    std::fs::write(output, image).map_err(|e| {
        // What was written of it is no image.
        let _ = std::fs::remove_file(output);
        PlotError::Io(format!("cannot write {}: {}", output.display(), io_message(&e)))
    })
}

/// Readies `output` for an image drawn from `input`.
fn ready(output: &Path, input: &Path) -> Result<(), PlotError> {
    prepare(output, &[input]).map_err(|e| match e {
        RunError::Log { path, message } => {
            PlotError::Io(format!("cannot write {}: {message}", path.display()))
        }
        RunError::Output { path, message } => {
            PlotError::BadInput(format!("refusing to write {}: {message}", path.display()))
        }
        RunError::Invalid(message) => PlotError::BadInput(message),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn panel(series: &[&[(f64, f64)]]) -> Panel {
        let mut p = Panel::new("wheel torques", "N m", &[]);
        p.series = series
            .iter()
            .enumerate()
            .map(|(i, pts)| Series { label: format!("tau_{}", i + 1), points: pts.to_vec() })
            .collect();
        p.fit_axes().unwrap();
        p
    }

    #[test]
    fn the_legend_goes_where_it_hides_no_line() {
        let t = |f: fn(f64) -> f64| {
            (0..=100).map(|k| (0.1 * f64::from(k), f(0.1 * f64::from(k)))).collect::<Vec<_>>()
        };
        // Nothing in the way: the upper right.
        let falling = t(|t| 1.0 - 0.1 * t);
        assert_eq!(panel(&[&falling]).quiet_corner(), SeriesLabelPosition::UpperRight);
        // The cart-arc's torques: two steady lines near the top of the
        // panel (the upper corners), one rising at the start.
        let (high, higher) = (t(|_| 0.9), t(|t| if t < 0.5 { 2.0 * t } else { 1.0 }));
        assert_eq!(panel(&[&high, &higher]).quiet_corner(), SeriesLabelPosition::LowerRight);
        // A rising line and one along the top: only the lower right is free.
        let (a, b) = (t(|t| t), t(|_| 10.0));
        assert_eq!(panel(&[&a, &b]).quiet_corner(), SeriesLabelPosition::LowerRight);
    }
}
