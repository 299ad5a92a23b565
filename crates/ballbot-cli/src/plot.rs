//! `ballbot plot`: a log's ball position, body angles and wheel torques over
//! time, in three stacked panels (like the thesis's figures 12 to 19).

use std::fmt;
use std::path::Path;

use ballbot_scenario::log::Messages;
use plotters::coord::Shift;
use plotters::prelude::*;
use serde_json::Value;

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
}

impl Panel {
    fn new(title: &'static str, unit: &'static str, names: &[&str]) -> Self {
        let series = names.iter().map(|n| Series { label: (*n).to_owned(), points: vec![] }).collect();
        Self { title, unit, series, axes: ((0.0, 1.0), (0.0, 1.0)) }
    }

    /// Sets the axes to hold every point; `None` when no axis can.
    fn fit_axes(&mut self) -> Option<()> {
        let all = || self.series.iter().flat_map(|s| s.points.iter());
        self.axes = (range(all().map(|p| p.0))?, range(all().map(|p| p.1))?);
        Some(())
    }
}

/// Reads the state and control channels of an MCAP log.
fn read(log: &Path) -> Result<[Panel; 3], PlotError> {
    let bytes =
        std::fs::read(log).map_err(|e| PlotError::Io(format!("cannot read {}: {e}", log.display())))?;
    let bad = |what: String| PlotError::BadInput(format!("{}: {what}", log.display()));
    let mut position = Panel::new("ball position", "m", &["x", "y"]);
    let mut angles = Panel::new("body angles", "rad", &["psi_x", "psi_y", "psi_z"]);
    // One series per wheel, as many as the log's robot has.
    let mut torques = Panel::new("wheel torques", "N m", &[]);
    for message in Messages::new(&bytes) {
        let message = message.map_err(|e| bad(format!("corrupt or truncated MCAP log: {e}")))?;
        let topic = message.channel.topic.as_str();
        if topic != "/ballbot/state" && topic != "/ballbot/control" {
            continue;
        }
        let v: Value = serde_json::from_slice(&message.data)
            .map_err(|e| bad(format!("corrupt log: a {topic} message is not JSON: {e}")))?;
        let t = message.log_time as f64 * 1e-9;
        let num =
            |v: &Value| v.as_f64().ok_or_else(|| bad(format!("corrupt log: non-numeric field in {topic}")));
        if topic == "/ballbot/state" {
            for s in &mut position.series {
                s.points.push((t, num(&v["q"][&s.label])?));
            }
            for s in &mut angles.series {
                s.points.push((t, num(&v["q"][&s.label])?));
            }
        } else {
            let wheels = v["applied"].as_array().map_or(0, Vec::len);
            if torques.series.is_empty() {
                torques.series =
                    (1..=wheels).map(|i| Series { label: format!("tau_{i}"), points: vec![] }).collect();
            }
            if wheels == 0 || wheels != torques.series.len() {
                return Err(bad(format!(
                    "corrupt log: a {topic} message has {wheels} applied torques, the first had {}",
                    torques.series.len()
                )));
            }
            for (i, s) in torques.series.iter_mut().enumerate() {
                s.points.push((t, num(&v["applied"][i])?));
            }
        }
    }
    if angles.series[0].points.is_empty() {
        return Err(bad("no /ballbot/state messages to plot".to_owned()));
    }
    let mut panels = [position, angles, torques];
    for panel in &mut panels {
        panel.fit_axes().ok_or_else(|| {
            bad(format!("cannot plot: the {} span more than an axis can hold", panel.title))
        })?;
    }
    Ok(panels)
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

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    panels: &[Panel; 3],
    title: &str,
) -> Result<(), String>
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
    for (area, panel) in root.split_evenly((3, 1)).iter().zip(panels) {
        let ((t0, t1), (y0, y1)) = panel.axes;
        let mut chart = ChartBuilder::on(area)
            .caption(panel.title, ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .build_cartesian_2d(t0.max(0.0)..t1, y0..y1)
            .map_err(err)?;
        chart.configure_mesh().x_desc("t (s)").y_desc(panel.unit).draw().map_err(err)?;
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
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
    }
    root.present().map_err(err)
}

/// Plots `log` to `output` (.svg or .png).
pub fn plot(log: &Path, output: &Path) -> Result<(), PlotError> {
    // One bundled font, so text renders the same everywhere without system fonts.
    plotters::style::register_font("sans-serif", FontStyle::Normal, dejavu::sans::regular())
        .map_err(|_| PlotError::Io("the bundled font failed to load".to_owned()))?;
    let panels = read(log)?;
    let title = format!("{}", log.file_stem().map_or_else(|| "log".into(), |s| s.to_string_lossy()));
    let size = (1200, 1200);
    let drawn = match output.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("svg") => draw(SVGBackend::new(output, size).into_drawing_area(), &panels, &title),
        Some("png") => draw(BitMapBackend::new(output, size).into_drawing_area(), &panels, &title),
        _ => {
            return Err(PlotError::BadInput(format!(
                "{}: the output must end in .svg or .png",
                output.display()
            )))
        }
    };
    drawn.map_err(|e| PlotError::Io(format!("cannot draw {}: {e}", output.display())))
}
