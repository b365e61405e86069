//! Figures as SVG and PNG (plotters): excitations (paper Fig. 3), muscle elongations (Fig. 6),
//! joint angles of both legs (Figs. 7-9) with Winter's mean +- SD at Earth gravity, ground
//! reaction forces, and a stick-figure strip. Each file is written completely or not at all.
//!
//! The figures read the state layout from the cycle ([`FullCycle::layout`]), so they draw any
//! skeleton's results; the stick figures need the skeleton to say how it is drawn
//! ([`StickFigure`], implemented for the paper's [`SevenSegment`] and for a renumbered
//! skeleton). [`save_report`] writes `report.html`, one self-contained page with the summary,
//! the figures and an animation.

mod report;
pub use report::save_report;

use contact::ContactModel;
use gait::model::GaitModel;
use gaitpred::results::{
    angle_deg, muscle_short_names, write_atomic, Derived, FullCycle, Joint, Reference,
};
use lowlimb_dyn::{Body, Permuted, SevenSegment, Skeleton};
use musculo_core::{Muscle, MusclePath};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// Why a figure could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// A file that cannot be written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// The drawing backend failed.
    #[error("drawing {stem}: {reason}")]
    Draw {
        /// The figure.
        stem: String,
        /// The backend's reason.
        reason: String,
    },
}

/// How a skeleton is drawn: polylines in world coordinates (m) at the configuration `q`, each
/// with the leg it belongs to (`None`: trunk and other bodies).
pub trait StickFigure: Skeleton {
    /// The lines of the figure at `q`.
    fn stick_lines(&self, q: &[f64]) -> Vec<(Option<usize>, Vec<[f64; 2]>)>;
}

impl StickFigure for SevenSegment {
    fn stick_lines(&self, q: &[f64]) -> Vec<(Option<usize>, Vec<[f64; 2]>)> {
        let st = self.body_states(q, &vec![0.0; q.len()]);
        let body = self.body();
        let p = |b: Body, local: [f64; 2]| st[b as usize].point(local).position;
        let hip = p(Body::Trunk, [0.0, 0.0]);
        let mut lines = vec![(None, vec![hip, p(Body::Trunk, [0.0, body.trunk.length_m])])];
        for (leg, (thigh, shank, foot)) in [
            (Body::ThighR, Body::ShankR, Body::FootR),
            (Body::ThighL, Body::ShankL, Body::FootL),
        ]
        .into_iter()
        .enumerate()
        {
            let ankle = p(shank, [0.0, -body.shank.length_m]);
            lines.push((
                Some(leg),
                vec![
                    hip,
                    p(thigh, [0.0, -body.thigh.length_m]),
                    ankle,
                    p(foot, [body.sole.heel_x_m, body.sole.sole_y_m]),
                    p(foot, [body.sole.toe_x_m, body.sole.sole_y_m]),
                    ankle,
                ],
            ));
        }
        lines
    }
}

impl StickFigure for lowlimb_dyn::FootWithToes {
    /// As the paper's skeleton, with the foot drawn as hindfoot (ankle, heel, MTP) and toes
    /// (MTP to toe tip).
    fn stick_lines(&self, q: &[f64]) -> Vec<(Option<usize>, Vec<[f64; 2]>)> {
        let st = self.body_states(q, &vec![0.0; q.len()]);
        let body = self.base().body();
        let p = |b: usize, local: [f64; 2]| st[b].point(local).position;
        let hip = p(0, [0.0, 0.0]);
        let mtp = self.mtp_point();
        let mut lines = vec![(None, vec![hip, p(0, [0.0, body.trunk.length_m])])];
        for (leg, first) in [(0usize, 1usize), (1, 5)] {
            let (thigh, shank, hind, toes) = (first, first + 1, first + 2, first + 3);
            let ankle = p(shank, [0.0, -body.shank.length_m]);
            let ball = p(hind, mtp);
            lines.push((
                Some(leg),
                vec![
                    hip,
                    p(thigh, [0.0, -body.thigh.length_m]),
                    ankle,
                    p(hind, [body.sole.heel_x_m, body.sole.sole_y_m]),
                    ball,
                    p(toes, [body.sole.toe_x_m - mtp[0], 0.0]),
                    ball,
                    ankle,
                ],
            ));
        }
        lines
    }
}

impl<S: StickFigure> StickFigure for Permuted<S> {
    fn stick_lines(&self, q: &[f64]) -> Vec<(Option<usize>, Vec<[f64; 2]>)> {
        // the legs of the inner skeleton are the same legs, in the same order
        self.inner().stick_lines(&self.to_inner(q))
    }
}

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // DejaVu Sans (Bitstream Vera license, assets/DejaVuSans-LICENSE.txt), so that PNGs
        // render text without system fonts.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            include_bytes!("../assets/DejaVuSans.ttf"),
        );
    });
}

/// One curve.
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Abscissa (cycle %).
    pub x: Vec<f64>,
    /// Ordinate.
    pub y: Vec<f64>,
    /// Dashed (drawn as points) instead of a solid line.
    pub dashed: bool,
}

impl Series {
    /// A solid line.
    pub fn line(label: impl Into<String>, color: RGBColor, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            color,
            x,
            y,
            dashed: false,
        }
    }
    /// Points (for an overlaid second curve).
    pub fn points(label: impl Into<String>, color: RGBColor, x: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            label: label.into(),
            color,
            x,
            y,
            dashed: true,
        }
    }
}

/// One panel with optional shaded band (e.g. measured mean +- SD).
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// Y-axis label (with unit).
    pub ylabel: String,
    /// Curves.
    pub series: Vec<Series>,
    /// `(x, lower, upper)` band.
    pub band: Option<(Vec<f64>, Vec<f64>, Vec<f64>)>,
    /// Shaded stretches of the abscissa `(from, to)`, e.g. the EMG-on periods of the muscle,
    /// labelled [`SPANS_LABEL`].
    pub spans: Vec<(f64, f64)>,
}

/// Legend label of [`Panel::spans`].
pub const SPANS_LABEL: &str = "EMG on (Perry 1992)";

type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// A drawing error of figure `stem` as a [`PlotError`].
fn drawing(stem: &str) -> impl Fn(Box<dyn std::error::Error>) -> PlotError + '_ {
    move |e| PlotError::Draw {
        stem: stem.into(),
        reason: e.to_string(),
    }
}

/// Writes `bytes` to `path` completely or not at all.
fn write_file(path: &Path, bytes: &[u8]) -> Result<(), PlotError> {
    write_atomic(path, bytes).map_err(|source| PlotError::Io {
        path: path.into(),
        source,
    })
}

/// Something drawn on any backend.
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static;
}

/// Renders `fig` to `<dir>/<stem>.svg` and `<dir>/<stem>.png`, each written completely or not
/// at all.
fn save_figure(
    dir: &Path,
    stem: &str,
    size: (u32, u32),
    fig: &impl Figure,
) -> Result<(), PlotError> {
    register_font();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        fig.draw(&root).map_err(drawing(stem))?;
        root.present().map_err(|e| drawing(stem)(Box::new(e)))?;
    }
    write_file(&dir.join(format!("{stem}.svg")), svg.as_bytes())?;
    let png = dir.join(format!("{stem}.png"));
    let tmp = gaitpred::output::partial_path(&png);
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        fig.draw(&root).map_err(drawing(stem))?;
        root.present().map_err(|e| drawing(stem)(Box::new(e)))?;
    }
    std::fs::rename(&tmp, &png).map_err(|source| PlotError::Io { path: png, source })
}

fn draw_panels<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Panel],
    cols: usize,
    x_axis: &XAxis,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let rows = panels.len().div_ceil(cols);
    let areas = root.split_evenly((rows, cols));
    for (p, area) in panels.iter().zip(areas.iter()) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &p.series {
            for &v in &s.y {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        if let Some((_, l, u)) = &p.band {
            for v in l.iter().chain(u) {
                lo = lo.min(*v);
                hi = hi.max(*v);
            }
        }
        if !lo.is_finite() {
            continue;
        }
        let pad = ((hi - lo) * 0.08).max(1e-3);
        // Head room above the curves for the legend, so that it does not cover them: at
        // least 35 % of the range, more for legends of more than four entries.
        let entries =
            p.series.len() + usize::from(p.band.is_some()) + usize::from(!p.spans.is_empty());
        let room = (0.09 * entries as f64).max(0.35);
        let top = hi + pad + room * (hi - lo + 2.0 * pad);
        let mut chart = ChartBuilder::on(area)
            .caption(&p.title, ("sans-serif", 15))
            .margin(6)
            .margin_right(16)
            .x_label_area_size(28)
            .y_label_area_size(44)
            .build_cartesian_2d(x_axis.range.0..x_axis.range.1, (lo - pad)..top)?;
        // Whole-number ticks over the gait cycle (every 10 %).
        let cycle_axis = x_axis.range == (0.0, 100.0);
        chart
            .configure_mesh()
            .x_labels(if cycle_axis { 11 } else { 8 })
            .x_label_formatter(&|v: &f64| {
                if cycle_axis {
                    format!("{:.0}", v)
                } else {
                    format!("{v:.2}")
                }
            })
            .x_desc(x_axis.label.as_str())
            .y_desc(&p.ylabel)
            .label_style(("sans-serif", 11))
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        let (y0, y1) = (lo - pad, top);
        for (i, &(a, b)) in p.spans.iter().enumerate() {
            let tint = RGBColor(255, 200, 120).mix(0.35);
            let drawn = chart.draw_series(std::iter::once(Rectangle::new(
                [(a, y0), (b, y1)],
                tint.filled(),
            )))?;
            if i == 0 {
                drawn.label(SPANS_LABEL).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 4), (x + 16, y + 4)], tint.filled())
                });
            }
        }
        if let Some((x, l, u)) = &p.band {
            let mut poly: Vec<(f64, f64)> = x.iter().copied().zip(u.iter().copied()).collect();
            poly.extend(x.iter().copied().zip(l.iter().copied()).rev());
            let grey = RGBColor(160, 160, 160).mix(0.35);
            chart
                .draw_series(std::iter::once(Polygon::new(poly, grey.filled())))?
                .label("measured (Winter), mean +- SD")
                .legend(move |(x, y)| Rectangle::new([(x, y - 4), (x + 16, y + 4)], grey.filled()));
        }
        for s in &p.series {
            let pts: Vec<(f64, f64)> = s.x.iter().copied().zip(s.y.iter().copied()).collect();
            let style = ShapeStyle::from(&s.color).stroke_width(2);
            if s.dashed {
                let c = s.color;
                chart
                    .draw_series(
                        pts.iter()
                            .map(move |&(x, y)| Circle::new((x, y), 2, c.filled())),
                    )?
                    .label(&s.label)
                    .legend(move |(x, y)| Circle::new((x + 8, y), 3, c.filled()));
            } else {
                let c = s.color;
                chart
                    .draw_series(LineSeries::new(pts, style))?
                    .label(&s.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], c));
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 11))
            .draw()?;
    }
    Ok(())
}

struct Panels<'a> {
    title: &'a str,
    panels: &'a [Panel],
    cols: usize,
    x_axis: XAxis,
}

/// The horizontal axis of a panel figure: label (with unit) and range.
#[derive(Clone, Debug)]
pub struct XAxis {
    /// Label.
    pub label: String,
    /// Range.
    pub range: (f64, f64),
}

impl XAxis {
    /// The gait cycle, 0-100 %.
    pub fn cycle() -> Self {
        Self {
            label: "gait cycle (%)".into(),
            range: (0.0, 100.0),
        }
    }
}

impl Figure for Panels<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw_panels(root, self.title, self.panels, self.cols, &self.x_axis)
    }
}

/// Renders the panels (over the gait cycle) to `<dir>/<stem>.svg` and `<dir>/<stem>.png`.
pub fn save_panels(
    dir: &Path,
    stem: &str,
    title: &str,
    panels: &[Panel],
    cols: usize,
) -> Result<(), PlotError> {
    save_panels_over(dir, stem, title, panels, cols, XAxis::cycle())
}

/// As [`save_panels`], over another horizontal axis.
pub fn save_panels_over(
    dir: &Path,
    stem: &str,
    title: &str,
    panels: &[Panel],
    cols: usize,
    x_axis: XAxis,
) -> Result<(), PlotError> {
    let rows = panels.len().div_ceil(cols) as u32;
    let size = (420 * cols as u32, 300 * rows + 40);
    save_figure(
        dir,
        stem,
        size,
        &Panels {
            title,
            panels,
            cols,
            x_axis,
        },
    )
}

/// Colours of the runs of a comparison, in order (repeated beyond eight); the first three
/// are [`RIGHT`], [`LEFT`] and [`OTHER`].
const RUN_COLOURS: [RGBColor; 8] = [
    RIGHT,
    LEFT,
    OTHER,
    RGBColor(150, 90, 0),
    RGBColor(120, 0, 150),
    RGBColor(0, 150, 160),
    RGBColor(220, 120, 0),
    RGBColor(0, 0, 0),
];

/// `compare.svg` and `compare.png` in `dir`: one panel per compared curve
/// (`gaitpred::compare::CURVES`: right hip, knee, ankle, vertical and fore-aft GRF), one line
/// per run, Winter's mean +- SD shaded.
pub fn save_comparison(
    dir: &Path,
    runs: &[gaitpred::compare::ComparedRun],
) -> Result<(), PlotError> {
    let reference = Reference::winter();
    let panels: Vec<Panel> = gaitpred::compare::CURVES
        .iter()
        .enumerate()
        .map(|(k, &(_, wcol, name, unit))| Panel {
            title: format!("{} (right)", name.replace('_', " ")),
            ylabel: if unit == "deg" {
                "angle (deg)".into()
            } else {
                "force (BW)".into()
            },
            series: runs
                .iter()
                .enumerate()
                .map(|(i, r)| {
                    Series::line(
                        r.label.clone(),
                        RUN_COLOURS[i % RUN_COLOURS.len()],
                        r.percent.clone(),
                        r.curves[k].clone(),
                    )
                })
                .collect(),
            band: measured_band(&reference, wcol),
            spans: Vec::new(),
        })
        .collect();
    save_panels(
        dir,
        "compare",
        "Results side by side; grey: Winter's measured walking, mean +- SD (right side)",
        &panels,
        3,
    )
}

/// The gait map of a sweep (`gait_map.svg`, `.png` in `dir`): Eq. 35 per distance against speed,
/// one panel per gravity, one curve per gait constraint and symmetry (converged or acceptable
/// cells only), the cheapest cell at each speed marked by a point.
pub fn save_gait_map(dir: &Path, rows: &[gaitpred::sweep::Row]) -> Result<(), PlotError> {
    let ok: Vec<&gaitpred::sweep::Row> = rows
        .iter()
        .filter(|r| matches!(r.status.as_str(), "converged" | "acceptable"))
        .collect();
    let mut gravities: Vec<f64> = ok.iter().map(|r| r.gravity_m_s2).collect();
    gravities.sort_by(f64::total_cmp);
    gravities.dedup();
    // The comparison's palette; its first five, as the gait map has always cycled through.
    let colours = &RUN_COLOURS[..5];
    let mut panels = Vec::new();
    let (mut vlo, mut vhi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &g in &gravities {
        let here: Vec<&&gaitpred::sweep::Row> = ok.iter().filter(|r| r.gravity_m_s2 == g).collect();
        let mut keys: Vec<(String, String)> = here
            .iter()
            .map(|r| (r.gait_constraint.clone(), r.symmetry.clone()))
            .collect();
        keys.sort();
        keys.dedup();
        let mut series = Vec::new();
        for (i, (gait, sym)) in keys.iter().enumerate() {
            let pts: Vec<&&&gaitpred::sweep::Row> = here
                .iter()
                .filter(|r| &r.gait_constraint == gait && &r.symmetry == sym)
                .collect();
            let x: Vec<f64> = pts.iter().map(|r| r.speed_m_s).collect();
            let y: Vec<f64> = pts.iter().map(|r| r.effort_per_distance).collect();
            for &v in &x {
                vlo = vlo.min(v);
                vhi = vhi.max(v);
            }
            series.push(Series::line(
                format!("{gait}, symmetry {sym}"),
                colours[i % colours.len()],
                x,
                y,
            ));
        }
        let mut speeds: Vec<f64> = here.iter().map(|r| r.speed_m_s).collect();
        speeds.sort_by(f64::total_cmp);
        speeds.dedup();
        let best: Vec<(f64, f64)> = speeds
            .iter()
            .filter_map(|&v| {
                here.iter()
                    .filter(|r| r.speed_m_s == v)
                    .map(|r| r.effort_per_distance)
                    .min_by(f64::total_cmp)
                    .map(|e| (v, e))
            })
            .collect();
        series.push(Series::points(
            "cheapest",
            BLACK,
            best.iter().map(|b| b.0).collect(),
            best.iter().map(|b| b.1).collect(),
        ));
        panels.push(Panel {
            title: format!("g = {g} m/s^2"),
            ylabel: "Eq. 35 per distance (s/m)".into(),
            series,
            band: None,
            spans: Vec::new(),
        });
    }
    if panels.is_empty() {
        return Ok(());
    }
    let pad = ((vhi - vlo) * 0.05).max(0.05);
    save_panels_over(
        dir,
        "gait_map",
        "Effort per distance against speed",
        &panels,
        panels.len().min(3),
        XAxis {
            label: "speed (m/s)".into(),
            range: (vlo - pad, vhi + pad),
        },
    )
}

const RIGHT: RGBColor = RGBColor(200, 30, 30);
const LEFT: RGBColor = RGBColor(30, 70, 200);
const OTHER: RGBColor = RGBColor(20, 140, 60);
const MEASURED: RGBColor = RGBColor(90, 90, 90);

fn percent(c: &FullCycle) -> Vec<f64> {
    let n = c.states.len() - 1;
    (0..=n).map(|k| 100.0 * k as f64 / n as f64).collect()
}

fn measured_band(r: &Reference, col: &str) -> Option<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let m = r.column(&format!("{col}_mean"))?;
    let s = r.column(&format!("{col}_sd"))?;
    Some((
        r.percent.clone(),
        m.iter().zip(s).map(|(a, b)| a - b).collect(),
        m.iter().zip(s).map(|(a, b)| a + b).collect(),
    ))
}

/// All figures of a cycle into `dir`; `overlay` adds a second cycle (e.g. the prediction under
/// a simulation) drawn as points. Returns the file stems written.
pub fn save_all<S: StickFigure, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    dir: &Path,
    c: &FullCycle,
    d: &Derived,
    overlay: Option<(&str, &FullCycle, &Derived)>,
) -> Result<Vec<String>, PlotError> {
    let pct = percent(c);
    let act = c.layout.act();
    let names = muscle_short_names(model);
    let earth = (model.skeleton.gravity_m_s2() - lowlimb_dyn::EARTH_GRAVITY).abs() < 0.05;
    let reference = Reference::winter();
    let g = model.skeleton.gravity_m_s2();
    let mut written = Vec::new();
    let ov_pct = overlay.map(|(_, oc, _)| percent(oc));
    let emg_periods = gaitpred::results::emg_on_periods();

    // Excitations and activations of the right leg (paper Fig. 3).
    let panels: Vec<Panel> = (0..c.layout.muscles_per_leg)
        .map(|i| {
            let mut series = vec![
                Series::line(
                    "excitation",
                    RIGHT,
                    pct.clone(),
                    c.controls.iter().map(|u| u[i]).collect(),
                ),
                Series::line(
                    "activation",
                    OTHER,
                    pct.clone(),
                    c.states.iter().map(|x| x[act + i]).collect(),
                ),
            ];
            if let (Some((lab, oc, _)), Some(op)) = (overlay, &ov_pct) {
                series.push(Series::points(
                    format!("activation ({lab})"),
                    LEFT,
                    op.clone(),
                    oc.states.iter().map(|x| x[oc.layout.act() + i]).collect(),
                ));
            }
            Panel {
                title: names[i].clone(),
                ylabel: "excitation, activation (-)".into(),
                series,
                band: None,
                // Perry's periods are of walking on Earth.
                spans: if earth {
                    emg_periods.get(&names[i]).cloned().unwrap_or_default()
                } else {
                    Vec::new()
                },
            }
        })
        .collect();
    save_panels(
        dir,
        "excitations",
        &format!("Right-leg excitations and activations, g = {g:.2} m/s^2"),
        &panels,
        4,
    )?;
    written.push("excitations".into());

    // Elongations (paper Fig. 6).
    let panels: Vec<Panel> = (0..c.layout.muscles_per_leg)
        .map(|i| {
            let mut series = vec![Series::line(
                "right",
                RIGHT,
                pct.clone(),
                d.elongation_mm.iter().map(|e| e[i]).collect(),
            )];
            if let (Some((lab, _, od)), Some(op)) = (overlay, &ov_pct) {
                series.push(Series::points(
                    lab,
                    LEFT,
                    op.clone(),
                    od.elongation_mm.iter().map(|e| e[i]).collect(),
                ));
            }
            Panel {
                title: names[i].clone(),
                ylabel: "elongation (mm)".into(),
                series,
                band: None,
                spans: Vec::new(),
            }
        })
        .collect();
    save_panels(
        dir,
        "elongations",
        "Muscle-tendon elongation from standing, right leg",
        &panels,
        4,
    )?;
    written.push("elongations".into());

    // Joint angles (Figs. 7-9).
    let panels: Vec<Panel> = Joint::ALL
        .iter()
        .map(|&j| {
            let col = format!("{}_deg", j.name());
            let mut series = vec![
                Series::line("right", RIGHT, pct.clone(), angle_deg(c, 0, j)),
                Series::line("left", LEFT, pct.clone(), angle_deg(c, 1, j)),
            ];
            if let (Some((lab, oc, _)), Some(op)) = (overlay, &ov_pct) {
                series.push(Series::points(
                    format!("right ({lab})"),
                    OTHER,
                    op.clone(),
                    angle_deg(oc, 0, j),
                ));
            }
            Panel {
                title: j.name().replace('_', " "),
                ylabel: "angle (deg)".into(),
                series,
                band: if earth {
                    measured_band(&reference, &col)
                } else {
                    None
                },
                spans: Vec::new(),
            }
        })
        .collect();
    save_panels(
        dir,
        "joint_angles",
        &if earth {
            "Joint angles; grey: Winter's measured walking, mean +- SD (right side)".to_string()
        } else {
            format!("Joint angles, g = {g:.2} m/s^2")
        },
        &panels,
        3,
    )?;
    written.push("joint_angles".into());

    // Ground reaction forces.
    let bw = d.body_weight_n;
    let comps = [
        ("vertical", 1, "grf_vertical_BW"),
        ("fore-aft", 0, "grf_fore_aft_BW"),
    ];
    let panels: Vec<Panel> = comps
        .iter()
        .map(|&(title, comp, col)| {
            let mut series = vec![
                Series::line(
                    "right",
                    RIGHT,
                    pct.clone(),
                    d.grf_n[0].iter().map(|f| f[comp] / bw).collect(),
                ),
                Series::line(
                    "left",
                    LEFT,
                    pct.clone(),
                    d.grf_n[1].iter().map(|f| f[comp] / bw).collect(),
                ),
            ];
            if let (Some((lab, _, od)), Some(op)) = (overlay, &ov_pct) {
                series.push(Series {
                    label: format!("right ({lab})"),
                    color: OTHER,
                    x: op.clone(),
                    y: od.grf_n[0]
                        .iter()
                        .map(|f| f[comp] / od.body_weight_n)
                        .collect(),
                    dashed: true,
                });
            }
            Panel {
                title: format!("{title} ground reaction force"),
                ylabel: "force (body weights)".into(),
                series,
                band: if earth {
                    measured_band(&reference, col)
                } else {
                    None
                },
                spans: Vec::new(),
            }
        })
        .collect();
    save_panels(
        dir,
        "grf",
        &format!("Ground reaction forces in body weights at g = {g:.2} m/s^2"),
        &panels,
        2,
    )?;
    written.push("grf".into());

    // Net joint moments (muscle plus passive, what inverse dynamics gives) and the muscles'
    // joint powers, both legs, normalised by body mass (N m/kg and W/kg, as gait labs report
    // them); at Earth gravity with Winter's one-subject moments (Appendix A) as a dashed line.
    let mass = model.skeleton.total_mass_kg();
    let winter_moments = gaitpred::results::Reference::winter_moments();
    let mut panels = Vec::new();
    for (what, unit) in [("moment", "N m/kg"), ("power", "W/kg")] {
        for (j, joint) in Joint::ALL.iter().enumerate() {
            let mut series: Vec<Series> = (0..c.layout.legs.len().min(2))
                .map(|leg| {
                    let y: Vec<f64> = (0..c.states.len())
                        .map(|k| {
                            let v = if what == "moment" {
                                d.muscle_moment_nm[k][leg][j] + d.passive_moment_nm[k][leg][j]
                            } else {
                                d.joint_power_w[k][leg][j]
                            };
                            v / mass
                        })
                        .collect();
                    Series::line(
                        if leg == 0 { "right" } else { "left" },
                        if leg == 0 { RIGHT } else { LEFT },
                        pct.clone(),
                        y,
                    )
                })
                .collect();
            let measured = winter_moments.column(&format!("{}_moment_nm_per_kg", joint.name()));
            if let (true, "moment", Some(y)) = (earth, what, measured) {
                series.push(Series {
                    label: "Winter App. A (1 subject)".into(),
                    color: MEASURED,
                    x: winter_moments.percent.clone(),
                    y: y.clone(),
                    dashed: true,
                });
            }
            let name = if what == "moment" {
                "net moment"
            } else {
                "muscle power"
            };
            panels.push(Panel {
                title: format!("{} {name}", joint.name().replace('_', " ")),
                ylabel: unit.into(),
                series,
                band: None,
                spans: Vec::new(),
            });
        }
    }
    save_panels(
        dir,
        "joint_moments",
        "Net joint moments and muscle powers (flexion / dorsiflexion +)",
        &panels,
        3,
    )?;
    written.push("joint_moments".into());

    stick_figures(model, dir, c)?;
    written.push("stick_figures".into());
    Ok(written)
}

struct Sticks<'a, S: StickFigure, M: Muscle, P: MusclePath, C: ContactModel> {
    model: &'a GaitModel<S, M, P, C>,
    c: &'a FullCycle,
}

impl<S: StickFigure, M: Muscle, P: MusclePath, C: ContactModel> Figure for Sticks<'_, S, M, P, C> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult
    where
        DB::ErrorType: 'static,
    {
        draw_sticks(root, self.model, self.c)
    }
}

fn draw_sticks<DB: DrawingBackend, S: StickFigure, M: Muscle, P: MusclePath, C: ContactModel>(
    root: &DrawingArea<DB, Shift>,
    model: &GaitModel<S, M, P, C>,
    c: &FullCycle,
) -> DrawResult
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE)?;
    let n = c.states.len() - 1;
    let frames = 10;
    let x_end = c.forward_position(n) + 0.6;
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!(
                "Stick figures every {:.0} % of the cycle (right leg red)",
                100.0 / frames as f64
            ),
            ("sans-serif", 16),
        )
        .margin(10)
        .x_label_area_size(28)
        .y_label_area_size(40)
        .build_cartesian_2d(-0.6..x_end, -0.1..1.9)?;
    chart
        .configure_mesh()
        .x_desc("forward (m)")
        .y_desc("up (m)")
        .label_style(("sans-serif", 11))
        .draw()?;
    chart.draw_series(std::iter::once(PathElement::new(
        vec![(-0.6, 0.0), (x_end, 0.0)],
        BLACK,
    )))?;
    let nq = c.layout.n_dof;
    for f in 0..=frames {
        let k = (f * n) / frames;
        // left leg first, so that the right one is drawn over it
        let mut lines = model.skeleton.stick_lines(&c.states[k][..nq]);
        lines.sort_by_key(|(leg, _)| std::cmp::Reverse(leg.map(|l| l as i64).unwrap_or(i64::MAX)));
        for (leg, pts) in lines {
            let color = match leg {
                None => BLACK,
                Some(0) => RIGHT,
                Some(_) => LEFT,
            };
            chart.draw_series(std::iter::once(PathElement::new(
                pts.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                ShapeStyle::from(&color).stroke_width(2),
            )))?;
        }
    }
    Ok(())
}

/// The stick-figure strip, `stick_figures.svg` and `.png`.
pub fn stick_figures<S: StickFigure, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    dir: &Path,
    c: &FullCycle,
) -> Result<(), PlotError> {
    let n = c.states.len() - 1;
    let width = ((c.forward_position(n) + 1.2) * 500.0).clamp(600.0, 4000.0) as u32;
    save_figure(dir, "stick_figures", (width, 560), &Sticks { model, c })
}

/// `analysis.svg`/`.png` of `gaitpred analyze`: the net joint moments (N m/kg) with the
/// reserves the static optimisation needed, and each muscle's static-optimisation activation,
/// both legs, over time.
pub fn save_analysis<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    dir: &Path,
    id: &gaitpred::analyze::InverseDynamics,
    so: &gaitpred::analyze::StaticOptimisation,
    strikes_r: &[f64],
) -> Result<(), PlotError> {
    // Perry's EMG-on periods, placed in each complete right cycle between heel strikes.
    let periods = gaitpred::results::emg_on_periods();
    let spans_of = |name: &str| -> Vec<(f64, f64)> {
        let Some(p) = periods.get(name) else {
            return Vec::new();
        };
        strikes_r
            .windows(2)
            .flat_map(|w| {
                p.iter().map(move |&(a, b)| {
                    (
                        w[0] + a / 100.0 * (w[1] - w[0]),
                        w[0] + b / 100.0 * (w[1] - w[0]),
                    )
                })
            })
            .collect()
    };
    let l = model.layout();
    let t = id.times.clone();
    let mass = model.skeleton.total_mass_kg();
    let sides = l.legs.len().min(2);
    let color = |leg: usize| if leg == 0 { RIGHT } else { LEFT };
    let side_name = |leg: usize| if leg == 0 { "right" } else { "left" };
    let mut panels = Vec::new();
    for (j, joint) in Joint::ALL.iter().enumerate() {
        let mut series = Vec::new();
        for leg in 0..sides {
            let c = joint.coordinate(&l.legs[leg]);
            series.push(Series::line(
                side_name(leg),
                color(leg),
                t.clone(),
                id.net_generalised_force
                    .iter()
                    .map(|q| q[c] / mass)
                    .collect(),
            ));
            series.push(Series {
                label: format!("{} reserve", side_name(leg)),
                color: color(leg),
                x: t.clone(),
                y: so.reserves.iter().map(|r| r[3 * leg + j] / mass).collect(),
                dashed: true,
            });
        }
        panels.push(Panel {
            title: format!("{} net moment", joint.name().replace('_', " ")),
            ylabel: "N m/kg".into(),
            series,
            band: None,
            spans: Vec::new(),
        });
    }
    let names = muscle_short_names(model);
    for (m, name) in names.iter().enumerate() {
        let series = (0..sides)
            .map(|leg| {
                let i = leg * l.muscles_per_leg + m;
                Series::line(
                    side_name(leg),
                    color(leg),
                    t.clone(),
                    so.activations.iter().map(|a| a[i]).collect(),
                )
            })
            .collect();
        panels.push(Panel {
            title: format!(
                "{} activation (static optimisation)",
                name.replace('_', " ")
            ),
            ylabel: "activation".into(),
            series,
            band: None,
            spans: spans_of(name),
        });
    }
    let range = (
        t.first().copied().unwrap_or(0.0),
        t.last().copied().unwrap_or(1.0),
    );
    save_panels_over(
        dir,
        "analysis",
        "Inverse dynamics and static optimisation (flexion / dorsiflexion +; dashed: reserves; shaded: EMG on, right cycles)",
        &panels,
        3,
        XAxis {
            label: "time (s)".into(),
            range,
        },
    )
}

/// The figure functions compiled here for the two built-in models, so that the crates that draw
/// them (the CLI, the tests) link to one copy in builds that share generic instances; see
/// `gaitpred::instances` (docs/performance.md, "Build and test time (CI)"). The count is the only
/// use. Compiled in builds with debug assertions only, like `gaitpred::instances`.
#[cfg(debug_assertions)]
#[doc(hidden)]
pub fn builtin_model_instances() -> usize {
    macro_rules! instances {
        ($s:ty, $c:ty) => {
            [
                save_all::<$s, musculo_core::HillMuscle, musculo_core::LinearPath, $c> as *const (),
                stick_figures::<$s, musculo_core::HillMuscle, musculo_core::LinearPath, $c>
                    as *const (),
                save_analysis::<$s, musculo_core::HillMuscle, musculo_core::LinearPath, $c>
                    as *const (),
                save_report::<$s, musculo_core::HillMuscle, musculo_core::LinearPath, $c>
                    as *const (),
            ]
        };
    }
    let paper = instances!(SevenSegment, contact::SoleContact);
    let toes = instances!(
        lowlimb_dyn::FootWithToes,
        contact::SplitContact<contact::SoleContact>
    );
    // Every address is read (none is null), so that no optimisation can drop the references
    // as dead code, and the instances with them.
    paper
        .iter()
        .chain(toes.iter())
        .filter(|p| !p.is_null())
        .count()
}
