//! `accuracy.png`: error (log) against cost (log) of the time step, one panel per scene
//! family: colour = quantity, solid line + dots = hertz, dashed line + triangles = hooke,
//! a cross = the `auto` default time step; the points of a line are the fractions of
//! t_R, labelled on the first line. The sixth panel is the skin sweep, whose errors do
//! not move: CPU time relative to the default skin, against the skin.

use super::scenes::Family;
use super::series::{Series, SkinCost, Sweep};
use super::setting::{Dt, Normal};
use super::StudyError;
use crate::error::{Error, Result};
use crate::post::{DrawError, DrawingError};
use plotters::chart::MeshStyle;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::{CoordTranslate, Shift};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::FontFamily;
use std::path::Path;

const WIDTH: u32 = 1800;
const HEIGHT: u32 = 1160;

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

/// A horizontal reference line of a panel (seed-to-seed difference).
#[derive(Debug, Clone)]
pub struct Floor {
    pub family: Family,
    pub quantity: String,
    pub error: f64,
}

struct Panel {
    title: String,
    series: Vec<Series>,
    floors: Vec<Floor>,
}

/// The time-step panels: one per family (impact heat and pile budget share one).
fn panels(series: &[Series], floors: &[Floor]) -> Vec<Panel> {
    use Family::*;
    let groups: [(&[Family], &str); 5] = [
        (&[ChungOoi], "Chung & Ooi tests 1-2: δmax, Fmax, t_c"),
        (&[Restitution], "Chung & Ooi test 3: restitution e"),
        (
            &[ImpactHeat, Budget],
            "Heat: impact heat and pile energy budget",
        ),
        (&[Hopper], "Hopper discharge rate"),
        (&[Drum], "Drum: mean temperature rise"),
    ];
    groups
        .iter()
        .map(|(fams, title)| Panel {
            title: format!("{title}: time step"),
            series: series
                .iter()
                .filter(|s| fams.contains(&s.family) && s.sweep == Sweep::Dt)
                .cloned()
                .collect(),
            floors: floors
                .iter()
                .filter(|l| fams.contains(&l.family))
                .cloned()
                .collect(),
        })
        .collect()
}

fn plotted(p: &super::series::Point) -> Option<(f64, f64)> {
    (p.error.is_finite() && p.error > 0.0 && p.seconds > 0.0).then_some((p.seconds, p.error))
}

/// Decade bounds around `lo..hi` (at least one decade), widened by a hair so that
/// both end decades get their tick.
fn decades(lo: f64, hi: f64) -> (f64, f64) {
    let a = lo.log10().floor();
    let mut b = hi.log10().ceil();
    if b <= a {
        b = a + 1.0;
    }
    (0.999 * 10f64.powf(a), 1.001 * 10f64.powf(b))
}

fn fmt_decade(v: &f64) -> String {
    let e = v.log10();
    if (e - e.round()).abs() > 1e-6 {
        return String::new();
    }
    let e = e.round() as i32;
    match e {
        -2..=2 => format!("{}", 10f64.powi(e)),
        _ => format!("1e{e}"),
    }
}

fn fmt_fraction(dt: Dt) -> String {
    match dt {
        Dt::Rayleigh(f) => format!("{f}"),
        Dt::Auto => "auto".into(),
    }
}

/// Render the plot of `series` to `out` (PNG).
pub fn render(series: &[Series], floors: &[Floor], skins: &[SkinCost], out: &Path) -> Result<()> {
    draw(series, floors, skins, out).map_err(|cause| -> Error {
        StudyError::Plot {
            file: out.to_path_buf(),
            cause,
        }
        .into()
    })
}

/// Draw the plot of `series` and write it to `out`.
fn draw(
    series: &[Series],
    floors: &[Floor],
    skins: &[SkinCost],
    out: &Path,
) -> std::result::Result<(), DrawError> {
    crate::post::map::ensure_font()?;
    let root = BitMapBackend::new(out, (WIDTH, HEIGHT)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        "Error against cost: every line is one quantity and model, its points the time step (fraction of the Rayleigh time t_R)",
        (FontFamily::SansSerif, 22).into_font().color(&BLACK),
    )?;
    let below_title = root.dim_in_pixel().1 as i32;
    let (body, foot) = root.split_vertically(below_title - 100);
    let lines = [
        ("colour: quantity    solid line + dots: hertz    dashed line + triangles: hooke    ×: auto (the default time step)    grey dashes: 1 % error    dotted: seed-to-seed difference (noise floor)", 17, BLACK),
        ("error against the closed form (Chung & Ooi, impact heat), the released energy (budget) or the finest time step of the same model (hopper, drum)", 15, RGBColor(60, 60, 60)),
        ("cost: CPU time of the step loops of the runs behind a point (summed over its cases) on 1 thread = their wall time on an idle core; point labels: the fraction of t_R. Skin: errors unchanged (accuracy.md), cost only", 15, RGBColor(60, 60, 60)),
    ];
    for (k, (text, size, colour)) in lines.iter().enumerate() {
        foot.draw_text(
            text,
            &(FontFamily::SansSerif, *size).into_font().color(colour),
            (20, 8 + 30 * k as i32),
        )?;
    }
    let areas = body.split_evenly((2, 3));
    for (area, panel) in areas.iter().zip(panels(series, floors)) {
        draw_panel(area, &panel)?;
    }
    if let Some(area) = areas.get(5) {
        draw_skins(area, skins)?;
    }
    root.present()?;
    Ok(())
}

type DrawResult = std::result::Result<(), DrawingError>;

/// The log-log chart of one time-step panel.
type PanelChart<'a> =
    ChartContext<'a, BitMapBackend<'a>, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

/// One time-step panel: the axes, the 1 % line, a line per series, the noise floors and
/// the legend.
fn draw_panel(area: &DrawingArea<BitMapBackend, Shift>, panel: &Panel) -> DrawResult {
    let title_font = (FontFamily::SansSerif, 19).into_font();
    let Some(((x0, x1), (y0, y1))) = panel_ranges(panel) else {
        area.draw_text(&panel.title, &title_font.color(&BLACK), (20, 10))?;
        area.draw_text("no data", &title_font.color(&BLACK), (20, 60))?;
        return Ok(());
    };
    let nx = (x1 / x0).log10().floor() as usize + 1;
    let ny = (y1 / y0).log10().floor() as usize + 1;
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, title_font)
        .margin(12)
        .margin_right(20)
        .x_label_area_size(48)
        .y_label_area_size(62)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(nx)
        .y_labels(ny)
        .x_label_formatter(&fmt_decade)
        .y_label_formatter(&fmt_decade)
        .x_desc("CPU time of the runs (s)")
        .y_desc("relative error");
    house_style(&mut mesh).draw()?;
    draw_one_percent(&mut chart, (x0, x1))?;
    let mut quantities: Vec<&str> = Vec::new();
    for s in &panel.series {
        if !quantities.contains(&s.quantity.as_str()) {
            quantities.push(&s.quantity);
        }
    }
    let colour =
        |q: &str| PALETTE[quantities.iter().position(|x| *x == q).unwrap_or(0) % PALETTE.len()];
    let mut labelled: Vec<&str> = Vec::new();
    for (k, s) in panel.series.iter().enumerate() {
        // one legend entry per quantity; the model is told by the line style
        let legend = !labelled.contains(&s.quantity.as_str());
        if legend {
            labelled.push(&s.quantity);
        }
        draw_series(&mut chart, s, colour(&s.quantity), legend)?;
        // label the points of the first line with their setting
        if k == 0 {
            label_fractions(&mut chart, s)?;
        }
    }
    for f in panel.floors.iter().filter(|f| f.error > 0.0) {
        chart.draw_series([DashedPathElement::new(
            [(x0, f.error), (x1, f.error)],
            3,
            5,
            colour(&f.quantity).stroke_width(2),
        )])?;
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperRight)
}

/// The decades that the points and the noise floors of a panel span, x then y, with room
/// above the highest point for the legend and at least 0.1 % to 2 % in y; `None` without
/// a point to plot.
fn panel_ranges(panel: &Panel) -> Option<((f64, f64), (f64, f64))> {
    let pts: Vec<(f64, f64)> = panel
        .series
        .iter()
        .flat_map(|s| s.points.iter().filter_map(plotted))
        .collect();
    if pts.is_empty() {
        return None;
    }
    let fold = |f: fn(f64, f64) -> f64, init: f64, sel: fn(&(f64, f64)) -> f64| {
        pts.iter().map(sel).fold(init, f)
    };
    let x = decades(
        fold(f64::min, f64::INFINITY, |p| p.0),
        fold(f64::max, 0.0, |p| p.0),
    );
    let floors = || panel.floors.iter().map(|f| f.error).filter(|&v| v > 0.0);
    let ylo = fold(f64::min, f64::INFINITY, |p| p.1)
        .min(floors().fold(f64::INFINITY, f64::min))
        .min(1e-3);
    let yhi = fold(f64::max, 0.0, |p| p.1).max(floors().fold(0.02, f64::max));
    Some((x, decades(ylo, 3.0 * yhi)))
}

/// The grey dashed line at 1 % error across the panel, labelled.
fn draw_one_percent(chart: &mut PanelChart<'_>, (x0, x1): (f64, f64)) -> DrawResult {
    let grey = RGBColor(120, 120, 120);
    chart.draw_series([DashedPathElement::new(
        [(x0, 1e-2), (x1, 1e-2)],
        8,
        6,
        grey.stroke_width(1),
    )])?;
    chart.draw_series([EmptyElement::at((x0, 1e-2))
        + Text::new(
            "1 %",
            (6, -18),
            (FontFamily::SansSerif, 14).into_font().color(&grey),
        )])?;
    Ok(())
}

/// One series' line through its fractions of t_R (solid with dots for hertz, dashed with
/// triangles for hooke), a cross at `auto`, and, with `legend`, its quantity's legend entry.
fn draw_series<'a>(
    chart: &mut PanelChart<'a>,
    s: &Series,
    c: RGBColor,
    legend: bool,
) -> DrawResult {
    let line: Vec<(f64, f64)> = s
        .points
        .iter()
        .filter(|p| p.setting.dt != Dt::Auto)
        .filter_map(plotted)
        .collect();
    let style = c.stroke_width(2);
    let hertz = s.normal == Normal::Hertz;
    let anno = if hertz {
        chart.draw_series([PathElement::new(line.clone(), style)])?
    } else {
        chart.draw_series([DashedPathElement::new(line.clone(), 10, 6, style)])?
    };
    if legend {
        anno.label(s.quantity.clone()).legend(move |(x, y)| {
            EmptyElement::at((x, y))
                + PathElement::new(vec![(-4, 0), (20, 0)], style.stroke_width(4))
        });
    }
    if hertz {
        chart.draw_series(line.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
    } else {
        chart.draw_series(line.iter().map(|&p| TriangleMarker::new(p, 6, style)))?;
    }
    if let Some(p) = s.at(Dt::Auto).and_then(plotted) {
        chart.draw_series([Cross::new(p, 8, c.stroke_width(3))])?;
    }
    Ok(())
}

/// The fraction of t_R beside each point of `s` but `auto`'s.
fn label_fractions(chart: &mut PanelChart<'_>, s: &Series) -> DrawResult {
    let font = (FontFamily::SansSerif, 14).into_font().color(&BLACK);
    for p in s.points.iter().filter(|p| p.setting.dt != Dt::Auto) {
        if let Some(xy) = plotted(p) {
            let text = fmt_fraction(p.setting.dt);
            chart.draw_series([EmptyElement::at(xy) + Text::new(text, (6, 4), font.clone())])?;
        }
    }
    Ok(())
}

/// The skin panel: CPU time relative to skin 0.5 against the skin, one line per scene.
fn draw_skins(area: &DrawingArea<BitMapBackend, Shift>, skins: &[SkinCost]) -> DrawResult {
    let title = "Neighbour skin at the auto time step (hertz): cost";
    let title_font = (FontFamily::SansSerif, 19).into_font();
    let rel: Vec<f64> = skins
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.1))
        .collect();
    if rel.is_empty() {
        area.draw_text(title, &title_font.color(&BLACK), (20, 10))?;
        area.draw_text("no data", &title_font.color(&BLACK), (20, 60))?;
        return Ok(());
    }
    let lo = rel.iter().copied().fold(1.0f64, f64::min);
    let hi = rel.iter().copied().fold(1.0f64, f64::max);
    let (y0, y1) = ((lo - 0.05).max(0.0), hi + 0.15 * (hi - lo).max(0.2));
    let mut chart = ChartBuilder::on(area)
        .caption(title, title_font)
        .margin(12)
        .margin_right(20)
        .x_label_area_size(48)
        .y_label_area_size(62)
        .build_cartesian_2d(0f64..1.1f64, y0..y1)?;
    let mut mesh = chart.configure_mesh();
    mesh.x_labels(12)
        .x_label_formatter(&|v: &f64| format!("{v:.1}"))
        .y_label_formatter(&|v: &f64| format!("{v:.2}"))
        .x_desc("skin (fraction of the largest radius)")
        .y_desc("CPU time / CPU time at skin 0.5");
    house_style(&mut mesh).draw()?;
    for (k, c) in skins.iter().enumerate() {
        let colour = PALETTE[k % PALETTE.len()];
        let style = colour.stroke_width(2);
        chart
            .draw_series([PathElement::new(c.points.clone(), style)])?
            .label(c.label.clone())
            .legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(-4, 0), (20, 0)], style.stroke_width(4))
            });
        chart.draw_series(c.points.iter().map(|&p| Circle::new(p, 4, colour.filled())))?;
    }
    draw_legend(&mut chart, SeriesLabelPosition::UpperMiddle)
}

/// Fonts and grid of every panel.
fn house_style<'m, 'a, 'b, X: Ranged, Y: Ranged, DB: DrawingBackend>(
    mesh: &'m mut MeshStyle<'a, 'b, X, Y, DB>,
) -> &'m mut MeshStyle<'a, 'b, X, Y, DB> {
    mesh.label_style((FontFamily::SansSerif, 15))
        .axis_desc_style((FontFamily::SansSerif, 16))
        .light_line_style(WHITE)
        .bold_line_style(RGBColor(225, 225, 225))
}

/// The legend box of a panel.
fn draw_legend<'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, BitMapBackend<'a>, CT>,
    pos: SeriesLabelPosition,
) -> DrawResult {
    chart
        .configure_series_labels()
        .position(pos)
        .margin(8)
        .background_style(WHITE.mix(0.9))
        .border_style(RGBColor(160, 160, 160))
        .label_font((FontFamily::SansSerif, 15))
        .draw()?;
    Ok(())
}
