//! `thermogran plot`: a run's status time series against time, one labelled panel per
//! quantity group, with units, to a PNG.
//!
//! The series are read from `result.h5` (`/status/<name>` with its `units`). Without
//! quantities the panels are the ones a process engineer looks at first
//! ([`DEFAULT_PANELS`]): temperatures, heat to particles and walls, removed mass, kinetic
//! energy; a panel whose quantities the run did not record is left out and named in
//! [`PlotInfo::missing`]. With quantities, each one is a panel of its own. Non-finite
//! values (a mean temperature with no particles left) break the line.

use std::path::{Path, PathBuf};

use plotters::prelude::*;
use plotters::style::FontFamily;

use super::map::PixelRect;
use super::DrawingError;
use crate::output::StatusSeries;

/// Default panels: title and the quantities drawn in it.
pub const DEFAULT_PANELS: &[(&str, &[&str])] = &[
    (
        "particle temperature",
        &["mean_temperature", "max_temperature"],
    ),
    ("heat received", &["heat_to_particles", "heat_to_walls"]),
    ("removed mass", &["removed_mass"]),
    ("kinetic energy", &["kinetic_energy"]),
];

/// Line colours, in the order of a panel's quantities (Okabe & Ito's colour-blind safe
/// palette, 2008).
pub const LINE_COLOURS: [[u8; 3]; 4] =
    [[0, 114, 178], [213, 94, 0], [0, 158, 115], [204, 121, 167]];

/// One panel as drawn.
#[derive(Debug, Clone)]
pub struct PanelInfo {
    pub title: String,
    pub quantities: Vec<String>,
    pub units: String,
    /// Its plotting rectangle (inside the axes).
    pub plot_area: PixelRect,
    /// Data ranges of its axes: time (s) and value.
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
}

/// What [`render_plot`] drew.
#[derive(Debug, Clone)]
pub struct PlotInfo {
    pub panels: Vec<PanelInfo>,
    /// Default panels left out, with the quantities the run's status lacked.
    pub missing: Vec<String>,
}

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("plot {}: {message}", .path.display())]
    Invalid { path: PathBuf, message: String },
    #[error("plot {}: cannot draw or write the image", .path.display())]
    Render {
        path: PathBuf,
        #[source]
        cause: DrawingError,
    },
}

/// A panel to draw: its title and the series in it.
type Panel<'a> = (String, Vec<&'a StatusSeries>);

/// Plot `quantities` (empty: the default panels) of `series` against its `time` to `out`.
pub fn render_plot(
    series: &[StatusSeries],
    quantities: &[String],
    title: &str,
    size: (u32, u32),
    out: &Path,
) -> Result<PlotInfo, PlotError> {
    let invalid = |message: String| PlotError::Invalid {
        path: out.to_path_buf(),
        message,
    };
    check_image(out, size).map_err(invalid)?;
    let time = series.iter().find(|s| s.name == "time").ok_or_else(|| {
        invalid(format!(
            "the run's status has no `time` (it has {}): add \"time\" to [output] status",
            series_names(series)
        ))
    })?;
    let (panels, missing) = choose_panels(series, quantities).map_err(invalid)?;
    crate::post::map::ensure_font().map_err(|e| invalid(e.to_string()))?;
    let panels = draw_panels(&panels, &time.values, title, size, out).map_err(|cause| {
        PlotError::Render {
            path: out.to_path_buf(),
            cause,
        }
    })?;
    Ok(PlotInfo { panels, missing })
}

/// Refuses an output name without `.png` and an image size outside 400x300 to
/// 16384x16384, with the message of [`PlotError::Invalid`].
fn check_image(out: &Path, (width, height): (u32, u32)) -> Result<(), String> {
    if out.extension().and_then(|e| e.to_str()) != Some("png") {
        return Err("the output file name must end in .png".into());
    }
    if !(400..=16384).contains(&width) || !(300..=16384).contains(&height) {
        return Err(format!(
            "image size {width}x{height} is out of range (400x300 to 16384x16384)"
        ));
    }
    Ok(())
}

/// The names of the recorded series, comma separated (for the messages).
fn series_names(series: &[StatusSeries]) -> String {
    series
        .iter()
        .map(|s| s.name.as_str())
        .collect::<Vec<_>>()
        .join(", ")
}

/// The panels to draw and the default panels left out: without `quantities` the
/// [`DEFAULT_PANELS`] with what the run recorded of each (one with nothing recorded is
/// named in the second list), else one panel per quantity, each of which must have been
/// recorded. At least one panel, else the message of [`PlotError::Invalid`].
fn choose_panels<'a>(
    series: &'a [StatusSeries],
    quantities: &[String],
) -> Result<(Vec<Panel<'a>>, Vec<String>), String> {
    let find = |q: &str| series.iter().find(|s| s.name == q);
    let mut panels: Vec<Panel> = Vec::new();
    let mut missing = Vec::new();
    if quantities.is_empty() {
        for (title, qs) in DEFAULT_PANELS {
            let have: Vec<&StatusSeries> = qs.iter().filter_map(|q| find(q)).collect();
            if have.is_empty() {
                missing.push(format!("{title} ({})", qs.join(", ")));
            } else {
                panels.push((title.to_string(), have));
            }
        }
    } else {
        for q in quantities {
            let s = find(q).ok_or_else(|| {
                format!(
                    "the run's status has no `{q}`; it has {}",
                    series_names(series)
                )
            })?;
            panels.push((q.clone(), vec![s]));
        }
    }
    if panels.is_empty() {
        return Err(format!(
            "none of the default quantities is in the run's status (it has {}): name some, or add them to [output] status",
            series_names(series)
        ));
    }
    Ok((panels, missing))
}

/// Draws the titled image of `panels` against `time`, in two columns when there are
/// several, and writes it to `out`.
fn draw_panels(
    panels: &[Panel],
    time: &[f64],
    title: &str,
    size: (u32, u32),
    out: &Path,
) -> DrawResult<Vec<PanelInfo>> {
    let root = BitMapBackend::new(out, size).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, (FontFamily::SansSerif, 24).into_font().color(&BLACK))?;
    let cols = if panels.len() > 1 { 2 } else { 1 };
    let rows = panels.len().div_ceil(cols);
    let areas = root.split_evenly((rows, cols));
    let mut info = Vec::new();
    for ((title, list), area) in panels.iter().zip(&areas) {
        info.push(draw_panel(area, title, list, time)?);
    }
    root.present()?;
    Ok(info)
}

type DrawResult<T> = std::result::Result<T, DrawingError>;

/// Finite (time, value) runs of a series: a non-finite value ends a run.
fn runs(t: &[f64], v: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![Vec::new()];
    for (&x, &y) in t.iter().zip(v) {
        if x.is_finite() && y.is_finite() {
            out.last_mut().expect("one run at least").push((x, y));
        } else if !out.last().is_some_and(Vec::is_empty) {
            out.push(Vec::new());
        }
    }
    out.retain(|r| !r.is_empty());
    out
}

/// Tick labels with as many decimals as the axis span needs (a temperature rise of
/// millikelvin at 293 K gets four), in exponent form for very large or small values.
fn label(v: f64, span: f64) -> String {
    let big = v.abs().max(span);
    if big != 0.0 && !(1e-3..1e6).contains(&big) {
        return format!("{v:.3e}");
    }
    let decimals = if span > 0.0 {
        (1.0 - span.log10().floor()).clamp(0.0, 9.0) as usize
    } else {
        3
    };
    format!("{v:.decimals$}")
}

/// Draws one panel of `list` against `time` in `area`: its caption with the units, the
/// axes with their labels, the lines and, with several series, their legend.
fn draw_panel(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    title: &str,
    list: &[&StatusSeries],
    time: &[f64],
) -> DrawResult<PanelInfo> {
    let lines: Vec<Vec<Vec<(f64, f64)>>> = list.iter().map(|s| runs(time, &s.values)).collect();
    let ((x0, x1), (y0, y1)) = panel_ranges(time, &lines);
    let units = list[0].units.clone();
    let unitless = units.is_empty() || units == "1";
    let with_units = if unitless {
        title.to_string()
    } else {
        format!("{title} ({units})")
    };
    let mut chart = ChartBuilder::on(area)
        .caption(&with_units, (FontFamily::SansSerif, 20).into_font())
        .margin(14)
        .margin_right(24)
        .x_label_area_size(46)
        .y_label_area_size(92)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let (xs, ys) = (x1 - x0, y1 - y0);
    let y_desc = if unitless {
        "count".to_string()
    } else {
        units.clone()
    };
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_desc)
        .x_label_formatter(&|v| label(*v, xs))
        .y_label_formatter(&|v| label(*v, ys))
        .label_style((FontFamily::SansSerif, 14))
        .axis_desc_style((FontFamily::SansSerif, 15))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    draw_lines(&mut chart, list, &lines)?;
    let (px, py) = chart.plotting_area().get_pixel_range();
    Ok(PanelInfo {
        title: with_units,
        quantities: list.iter().map(|s| s.name.clone()).collect(),
        units,
        plot_area: PixelRect {
            left: px.start,
            top: py.start,
            right: px.end,
            bottom: py.end,
        },
        x_range: (x0, x1),
        y_range: (y0, y1),
    })
}

/// The axes' ranges of a panel, time and value: the whole run in time (0 to 1, or one
/// second from the first time, when the times do not span an interval); the lines' values
/// with 5 % room above and below, or a narrow band around a constant value (up to
/// rounding: a mean of equal temperatures), which is then drawn mid-panel.
fn panel_ranges(time: &[f64], lines: &[Vec<Vec<(f64, f64)>>]) -> ((f64, f64), (f64, f64)) {
    let finite = |v: &mut dyn Iterator<Item = f64>| {
        v.filter(|x| x.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            })
    };
    let (mut x0, mut x1) = finite(&mut time.iter().copied());
    let (mut y0, mut y1) = finite(&mut lines.iter().flatten().flatten().map(|p| p.1));
    if x0.is_nan() || x1.is_nan() || x0 >= x1 {
        (x0, x1) = if x0.is_finite() {
            (x0, x0 + 1.0)
        } else {
            (0.0, 1.0)
        };
    }
    let spread = y1 - y0 > 1e-9 * y0.abs().max(y1.abs()); // false for NaN too
    if !spread {
        let c = if y0.is_finite() { 0.5 * (y0 + y1) } else { 0.0 };
        let h = (c.abs() * 1e-4).max(1e-12);
        (y0, y1) = (c - h, c + h);
    } else {
        let pad = 0.05 * (y1 - y0);
        (y0, y1) = (y0 - pad, y1 + pad);
    }
    ((x0, x1), (y0, y1))
}

/// Draws each series' finite runs (`lines`, by series) in its colour of [`LINE_COLOURS`]
/// and, with several series, a legend of their names in the upper left.
fn draw_lines<'a>(
    chart: &mut ChartContext<
        'a,
        BitMapBackend<'a>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    list: &[&StatusSeries],
    lines: &[Vec<Vec<(f64, f64)>>],
) -> DrawResult<()> {
    for (k, (s, runs)) in list.iter().zip(lines).enumerate() {
        let [r, g, b] = LINE_COLOURS[k % LINE_COLOURS.len()];
        let colour = RGBColor(r, g, b);
        for (j, run) in runs.iter().enumerate() {
            let drawn = chart.draw_series(std::iter::once(PathElement::new(
                run.clone(),
                colour.stroke_width(2),
            )))?;
            if j == 0 && list.len() > 1 {
                drawn.label(s.name.as_str()).legend(move |(x, y)| {
                    PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            }
        }
    }
    if list.len() > 1 {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font((FontFamily::SansSerif, 14))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_break_at_non_finite_values() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let v = [1.0, f64::NAN, 2.0, 3.0, f64::INFINITY];
        assert_eq!(
            runs(&t, &v),
            vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]
        );
    }

    #[test]
    fn labels_resolve_the_span() {
        // a rise of 4 mK at 293 K: ticks 1 mK apart must differ in their labels
        assert_ne!(label(293.151, 0.004), label(293.152, 0.004));
        assert_eq!(label(0.5, 1.0), "0.5");
        assert_eq!(label(2.0e-7, 1e-6), "2.000e-7");
    }
}
