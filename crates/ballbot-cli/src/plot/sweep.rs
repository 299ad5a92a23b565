//! `ballbot plot RESULTS.parquet`: a sweep's results. Over two grid axes,
//! the region of attraction as a success map (the share of a grid point's
//! draws that completed, the 50 % boundary drawn between cells); over one,
//! the success share along it; for a Monte Carlo study, the success rate
//! with its 95 % (Wilson) interval in the title and histograms of the
//! settling time and peak torque.

use std::path::Path;

use ballbot_scenario::sweep::results::{keys, Cell};
use ballbot_scenario::sweep::Results;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::{tick, Figure, PlotError};

/// A grid axis of the results: its path and values.
struct Axis {
    path: String,
    values: Vec<f64>,
}

/// The success share of each grid point of the first two grid axes (or the
/// first alone), the others' points and the draws taken together.
struct Map {
    axes: Vec<Axis>,
    /// Completed and all cases per point, the last axis fastest.
    counts: Vec<(u64, u64)>,
}

/// A histogram's title, unit and values.
struct Histogram {
    title: String,
    values: Vec<f64>,
}

/// The figure of a sweep's results.
pub(super) struct SweepFigure {
    title: String,
    map: Option<Map>,
    histograms: Vec<Histogram>,
}

/// Whether `path` is a Parquet file: a regular file (opening a FIFO would
/// wait for a writer) whose first four bytes say `PAR1`.
pub(super) fn is_results(path: &Path) -> bool {
    let mut magic = [0u8; 4];
    std::fs::metadata(path).is_ok_and(|m| m.is_file())
        && std::fs::File::open(path).and_then(|mut f| std::io::Read::read_exact(&mut f, &mut magic)).is_ok()
        && &magic == b"PAR1"
}

/// The Wilson score interval of `k` successes in `n` at 95 %.
pub(super) fn wilson(k: u64, n: u64) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (z, n, p) = (1.959_963_984_540_054, n as f64, k as f64 / n as f64);
    let centre = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let half = z / (1.0 + z * z / n) * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt();
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// Reads the results at `path` into their figure.
pub(super) fn read(path: &Path, title: String) -> Result<SweepFigure, PlotError> {
    let bad = |what: String| PlotError::BadInput(format!("{}: {what}", path.display()));
    let results = Results::read(path).map_err(PlotError::BadInput)?;
    let outcome = results
        .column("outcome")
        .ok_or_else(|| bad("no `outcome` column to plot: record \"outcome\" in the sweep".into()))?;
    let done: Vec<bool> = results.rows.iter().map(|r| r[outcome] == Cell::Text("completed".into())).collect();
    let axes: Vec<serde_json::Value> =
        serde_json::from_str(results.metadata.get(keys::AXES).map_or("[]", String::as_str))
            .map_err(|e| bad(format!("corrupt `{}` metadata: {e}", keys::AXES)))?;
    let axes: Vec<Axis> = axes
        .iter()
        .filter_map(|a| {
            let values: Vec<f64> =
                a["values"].as_array()?.iter().filter_map(serde_json::Value::as_f64).collect();
            Some(Axis { path: a["path"].as_str()?.to_owned(), values })
        })
        .collect();
    // The axes of more than one value, at most two, are the map's.
    let shown: Vec<usize> = (0..axes.len()).filter(|&k| axes[k].values.len() > 1).take(2).collect();
    let map = if shown.is_empty() {
        None
    } else {
        let columns: Vec<usize> = shown
            .iter()
            .map(|&k| {
                results.column(&axes[k].path).ok_or_else(|| bad(format!("no column `{}`", axes[k].path)))
            })
            .collect::<Result<_, _>>()?;
        let sizes: Vec<usize> = shown.iter().map(|&k| axes[k].values.len()).collect();
        let mut counts = vec![(0u64, 0u64); sizes.iter().product()];
        for (row, ok) in results.rows.iter().zip(&done) {
            let mut point = 0;
            for ((&column, &k), size) in columns.iter().zip(&shown).zip(&sizes) {
                let v =
                    row[column].as_f64().ok_or_else(|| bad(format!("a row without `{}`", axes[k].path)))?;
                let i = axes[k].values.iter().position(|x| *x == v).ok_or_else(|| {
                    bad(format!("a row's `{}` = {v} is none of its grid's values", axes[k].path))
                })?;
                point = point * size + i;
            }
            counts[point].0 += u64::from(*ok);
            counts[point].1 += 1;
        }
        let axes = axes.into_iter().enumerate().filter(|(k, _)| shown.contains(k)).map(|(_, a)| a).collect();
        Some(Map { axes, counts })
    };
    let (k, n) = (done.iter().filter(|d| **d).count() as u64, done.len() as u64);
    let (lo, hi) = wilson(k, n);
    let title = format!(
        "{title}: {k} of {n} completed, {:.1} % (95 % interval {:.1} to {:.1} %)",
        100.0 * k as f64 / n.max(1) as f64,
        100.0 * lo,
        100.0 * hi
    );
    let histograms = [("settling_time", "settling time (s)"), ("peak_torque", "peak torque (N m)")]
        .iter()
        .filter_map(|(column, label)| {
            let c = results.column(column)?;
            let values: Vec<f64> =
                results.rows.iter().filter_map(|r| r[c].as_f64()).filter(|v| v.is_finite()).collect();
            (!values.is_empty()).then(|| Histogram { title: (*label).to_owned(), values })
        })
        .collect();
    Ok(SweepFigure { title, map, histograms })
}

/// Red (none completed) through yellow to green (all did).
fn share_color(share: f64) -> RGBColor {
    let s = share.clamp(0.0, 1.0);
    let (r, g) = if s < 0.5 { (1.0, 2.0 * s) } else { (2.0 * (1.0 - s), 1.0) };
    RGBColor((215.0 * r + 30.0) as u8, (180.0 * g + 40.0) as u8, 60)
}

/// The edges of cell `i` of `values` (midway to its neighbours).
fn edges(values: &[f64], i: usize) -> (f64, f64) {
    let half = |a: f64, b: f64| 0.5 * (a + b);
    let lo = if i == 0 { values[0] - 0.5 * (values[1] - values[0]) } else { half(values[i - 1], values[i]) };
    let n = values.len();
    let hi = if i + 1 == n {
        values[n - 1] + 0.5 * (values[n - 1] - values[n - 2])
    } else {
        half(values[i], values[i + 1])
    };
    (lo, hi)
}

impl Figure for SweepFigure {
    fn height(&self) -> u32 {
        let map = if self.map.is_some() { 900 } else { 0 };
        (map + 400 * self.histograms.len() as u32).max(400)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> Result<(), String>
    where
        DB::ErrorType: 'static,
    {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(&self.title, ("sans-serif", 20)).map_err(err)?;
        let histograms = match &self.map {
            Some(map) if self.histograms.is_empty() => return draw_map(&root, map).map_err(err),
            Some(map) => {
                let (top, rest) = root.split_vertically(900 - 30);
                draw_map(&top, map).map_err(err)?;
                rest
            }
            None => root,
        };
        for (a, h) in histograms.split_evenly((self.histograms.len().max(1), 1)).iter().zip(&self.histograms)
        {
            draw_histogram(a, h).map_err(err)?;
        }
        Ok(())
    }
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn draw_map<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, map: &Map) -> DrawResult<DB> {
    let share = |i: usize| {
        let (k, n) = map.counts[i];
        if n == 0 {
            f64::NAN
        } else {
            k as f64 / n as f64
        }
    };
    let across = &map.axes[0];
    let (x0, x1) = (edges(&across.values, 0).0, edges(&across.values, across.values.len() - 1).1);
    if map.axes.len() == 1 {
        let mut chart = ChartBuilder::on(area)
            .caption("completed share along the grid", ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, 0.0..1.05)?;
        chart
            .configure_mesh()
            .x_desc(across.path.as_str())
            .y_desc("completed")
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .draw()?;
        let points: Vec<(f64, f64)> = across.values.iter().enumerate().map(|(i, v)| (*v, share(i))).collect();
        chart.draw_series(LineSeries::new(points.iter().copied(), BLUE.stroke_width(2)))?;
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, BLUE.filled())))?;
        return Ok(());
    }
    let up = &map.axes[1];
    let (y0, y1) = (edges(&up.values, 0).0, edges(&up.values, up.values.len() - 1).1);
    let mut chart = ChartBuilder::on(area)
        .caption(
            "region of attraction: share of cases completed (green all, red none), 50 % boundary in black",
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(across.path.as_str())
        .y_desc(up.path.as_str())
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()?;
    let (nx, ny) = (across.values.len(), up.values.len());
    let cell = |i: usize, j: usize| (edges(&across.values, i), edges(&up.values, j));
    chart.draw_series((0..nx).flat_map(|i| (0..ny).map(move |j| (i, j))).map(|(i, j)| {
        let ((a, b), (c, d)) = cell(i, j);
        let s = share(i * ny + j);
        let color = if s.is_nan() { RGBColor(220, 220, 220) } else { share_color(s) };
        Rectangle::new([(a, c), (b, d)], color.filled())
    }))?;
    // The boundary: each edge between a cell at or above half and one below.
    let inside = |i: usize, j: usize| share(i * ny + j) >= 0.5;
    let mut boundary = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            let ((_, b), (c, d)) = cell(i, j);
            if i + 1 < nx && inside(i, j) != inside(i + 1, j) {
                boundary.push(vec![(b, c), (b, d)]);
            }
            let ((a, b), (_, d)) = cell(i, j);
            if j + 1 < ny && inside(i, j) != inside(i, j + 1) {
                boundary.push(vec![(a, d), (b, d)]);
            }
        }
    }
    chart
        .draw_series(boundary.into_iter().map(|segment| PathElement::new(segment, BLACK.stroke_width(3))))?;
    Ok(())
}

fn draw_histogram<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, h: &Histogram) -> DrawResult<DB> {
    const BINS: usize = 30;
    let (lo, hi) =
        h.values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
    // Values all alike still get bins of a width the ticks can show.
    let span = (hi - lo).max(1e-3 * hi.abs().max(1e-3));
    let lo = lo - 0.5 * (span - (hi - lo));
    let width = span / BINS as f64;
    let mut counts = [0u32; BINS];
    for v in &h.values {
        counts[(((v - lo) / width) as usize).min(BINS - 1)] += 1;
    }
    let top = f64::from(*counts.iter().max().unwrap_or(&1)) * 1.1;
    let mut chart = ChartBuilder::on(area)
        .caption(format!("{} ({} cases)", h.title, h.values.len()), ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(lo..lo + width * BINS as f64, 0.0..top)?;
    chart
        .configure_mesh()
        .x_desc(h.title.as_str())
        .y_desc("cases")
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()?;
    chart.draw_series(counts.iter().enumerate().map(|(i, &c)| {
        let a = lo + width * i as f64;
        Rectangle::new([(a, 0.0), (a + width, f64::from(c))], RGBColor(31, 119, 180).filled())
    }))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_wilson_interval_matches_its_published_values() {
        // Newcombe (1998), table I: 81 of 263 gives 0.2553 to 0.3662; 0 of
        // 10 gives 0 to 0.2775; 1 of 29 gives 0.0061 to 0.1718.
        let close = |(a, b): (f64, f64), (c, d): (f64, f64)| (a - c).abs() < 5e-5 && (b - d).abs() < 5e-5;
        assert!(close(wilson(81, 263), (0.2553, 0.3662)), "{:?}", wilson(81, 263));
        assert!(close(wilson(0, 10), (0.0, 0.2775)), "{:?}", wilson(0, 10));
        assert!(close(wilson(1, 29), (0.0061, 0.1718)), "{:?}", wilson(1, 29));
    }
}
