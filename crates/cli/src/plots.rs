//! Figures of a scenario run, each written as PNG and SVG (plotters; the PNG text uses the
//! bundled DejaVu Sans, so no system font library is needed).

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use sim::ScenarioResult;
use std::path::Path;
use std::sync::OnceLock;
use tremor::spectral::welch;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");
const COLOURS: [RGBColor; 5] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
];

fn register_font() -> Result<()> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font("sans-serif", FontStyle::Normal, FONT).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(anyhow!("the bundled font could not be registered"))
    }
}

/// One curve (or, with `markers`, a set of points, with `front` drawn as a line through some
/// of them in the same colour).
struct Series {
    name: String,
    points: Vec<(f64, f64)>,
    dashed: bool,
    markers: bool,
    front: Vec<(f64, f64)>,
}

/// A figure of one or two stacked panels sharing the x axis.
struct Figure {
    title: String,
    x_label: String,
    panels: Vec<(String, Vec<Series>)>,
    /// A shaded x band (e.g. the tremor band of a PSD).
    band: Option<(f64, f64)>,
    log_y: bool,
}

fn bounds(series: &[Series], log_y: bool) -> (f64, f64, f64, f64) {
    let mut b = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in series {
        for &(x, y) in &s.points {
            if log_y && y <= 0.0 {
                continue;
            }
            b = (b.0.min(x), b.1.max(x), b.2.min(y), b.3.max(y));
        }
    }
    if !b.0.is_finite() {
        return (0.0, 1.0, 0.0, 1.0);
    }
    if b.1 <= b.0 {
        b.1 = b.0 + 1.0;
    }
    if log_y {
        (b.0, b.1, b.2.max(b.3 * 1e-8), b.3 * 2.0)
    } else {
        let pad = 0.05 * (b.3 - b.2).max(1e-9);
        (b.0, b.1, b.2 - pad, b.3 + pad)
    }
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("plot: {e:?}");
    root.fill(&WHITE).map_err(err)?;
    let root = root.titled(&fig.title, ("sans-serif", 22)).map_err(err)?;
    let areas = root.split_evenly((fig.panels.len(), 1));
    for (area, (y_label, series)) in areas.iter().zip(&fig.panels) {
        let (x0, x1, y0, y1) = bounds(series, fig.log_y);
        let mut builder = ChartBuilder::on(area);
        builder
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(80);
        let style = |i: usize, dashed: bool| {
            let c = COLOURS[i % COLOURS.len()];
            if dashed {
                c.mix(0.6).stroke_width(1)
            } else {
                c.stroke_width(2)
            }
        };
        macro_rules! body {
            ($chart:expr, $fmt:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(fig.x_label.as_str())
                    .y_desc(y_label.as_str())
                    .y_label_formatter($fmt)
                    .label_style(("sans-serif", 14))
                    .draw()
                    .map_err(err)?;
                if let Some((lo, hi)) = fig.band {
                    let (ylo, yhi) = (y0, y1);
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(lo, ylo), (hi, yhi)],
                            RGBColor(255, 230, 150).mix(0.5).filled(),
                        )))
                        .map_err(err)?
                        .label(format!("tremor band {lo}-{hi} Hz"))
                        .legend(|(x, y)| {
                            Rectangle::new(
                                [(x, y - 5), (x + 18, y + 5)],
                                RGBColor(255, 230, 150).filled(),
                            )
                        });
                }
                for (i, s) in series.iter().enumerate() {
                    let st = style(i, s.dashed);
                    if s.markers {
                        let c = COLOURS[i % COLOURS.len()];
                        chart
                            .draw_series(s.points.iter().map(|p| Circle::new(*p, 4, c.filled())))
                            .map_err(err)?
                            .label(s.name.as_str())
                            .legend(move |(x, y)| Circle::new((x + 9, y), 4, c.filled()));
                        chart
                            .draw_series(LineSeries::new(s.front.iter().copied(), st))
                            .map_err(err)?;
                        continue;
                    }
                    chart
                        .draw_series(LineSeries::new(
                            s.points.iter().copied().filter(|p| !fig.log_y || p.1 > 0.0),
                            st,
                        ))
                        .map_err(err)?
                        .label(s.name.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], st));
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 13))
                    .draw()
                    .map_err(err)?;
            }};
        }
        if fig.log_y {
            body!(
                builder
                    .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                    .map_err(err)?,
                &|v: &f64| format!("{v:.0e}")
            );
        } else {
            body!(
                builder.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?,
                &|v: &f64| format!("{v:.3}")
            );
        }
    }
    root.present().map_err(err)?;
    Ok(())
}

fn save(dir: &Path, stem: &str, fig: &Figure) -> Result<()> {
    register_font()?;
    let size = (1000, if fig.panels.len() > 1 { 760 } else { 480 });
    let png = dir.join(format!("{stem}.png"));
    draw(BitMapBackend::new(&png, size).into_drawing_area(), fig)?;
    let svg = dir.join(format!("{stem}.svg"));
    draw(SVGBackend::new(&svg, size).into_drawing_area(), fig)?;
    Ok(())
}

/// Extracts one axis of one run as (t, value) points.
type AxisPoints<'a> = &'a dyn Fn(&sim::ControllerRun, usize) -> Vec<(f64, f64)>;

/// Writes the figures of `result` into `dir`: angles and references, errors, torques, the
/// error PSD with the tremor band, and the MPC solve-time histogram.
pub fn write_all(dir: &Path, result: &ScenarioResult, band: (f64, f64)) -> Result<Vec<String>> {
    let axes = ["RUD", "FE"];
    let mut written = Vec::new();
    let per_axis = |f: AxisPoints, with_ref: bool| -> Vec<(String, Vec<Series>)> {
        (0..2)
            .map(|a| {
                let mut series: Vec<Series> = result
                    .runs
                    .iter()
                    .map(|r| Series {
                        name: r.key.to_string(),
                        points: f(r, a),
                        dashed: false,
                        markers: false,
                        front: Vec::new(),
                    })
                    .collect();
                if with_ref {
                    if let Some(r) = result.runs.first() {
                        series.push(Series {
                            name: "reference".into(),
                            points: r
                                .trace
                                .t
                                .iter()
                                .zip(&r.trace.x_ref)
                                .map(|(t, x)| (*t, x[a]))
                                .collect(),
                            dashed: true,
                            markers: false,
                            front: Vec::new(),
                        });
                    }
                }
                (format!("{} (rad)", axes[a]), series)
            })
            .collect()
    };
    let angles = Figure {
        title: format!("{}: wrist angles", result.name),
        x_label: "t (s)".into(),
        panels: per_axis(
            &|r, a| {
                r.trace
                    .t
                    .iter()
                    .zip(&r.trace.x)
                    .map(|(t, x)| (*t, x[a]))
                    .collect()
            },
            true,
        ),
        band: None,
        log_y: false,
    };
    save(dir, "angles", &angles)?;
    written.push("angles".to_string());
    let errors = Figure {
        title: format!("{}: tracking error (reference - angle)", result.name),
        x_label: "t (s)".into(),
        panels: per_axis(
            &|r, a| {
                r.trace
                    .t
                    .iter()
                    .zip(r.trace.x.iter().zip(&r.trace.x_ref))
                    .map(|(t, (x, xr))| (*t, xr[a] - x[a]))
                    .collect()
            },
            false,
        ),
        band: None,
        log_y: false,
    };
    save(dir, "errors", &errors)?;
    written.push("errors".to_string());
    let mut torques = Figure {
        title: format!("{}: device torques", result.name),
        x_label: "t (s)".into(),
        panels: per_axis(
            &|r, a| {
                r.trace
                    .t
                    .iter()
                    .zip(&r.trace.u)
                    .map(|(t, u)| (*t, u[a]))
                    .collect()
            },
            false,
        ),
        band: None,
        log_y: false,
    };
    for (a, p) in torques.panels.iter_mut().enumerate() {
        p.0 = format!("u{} (N m)", a + 1);
    }
    save(dir, "torques", &torques)?;
    written.push("torques".to_string());
    let psd_panels: Vec<(String, Vec<Series>)> = (0..2)
        .map(|a| {
            let series = result
                .runs
                .iter()
                .filter_map(|r| {
                    let dt = r.trace.t.get(1).copied().unwrap_or(0.002);
                    let e: Vec<f64> = r
                        .trace
                        .x
                        .iter()
                        .zip(&r.trace.x_ref)
                        .map(|(x, xr)| xr[a] - x[a])
                        .collect();
                    welch(&e, 1.0 / dt, 1000).map(|p| Series {
                        name: r.key.to_string(),
                        points: p
                            .freqs
                            .iter()
                            .zip(&p.power)
                            .filter(|(f, _)| **f > 0.0 && **f <= 20.0)
                            .map(|(f, v)| (*f, *v))
                            .collect(),
                        dashed: false,
                        markers: false,
                        front: Vec::new(),
                    })
                })
                .collect();
            (format!("{} error PSD (rad^2/Hz)", axes[a]), series)
        })
        .collect();
    if psd_panels.iter().all(|p| !p.1.is_empty()) {
        save(
            dir,
            "error_psd",
            &Figure {
                title: format!("{}: error power spectral density", result.name),
                x_label: "f (Hz)".into(),
                panels: psd_panels,
                band: Some(band),
                log_y: true,
            },
        )?;
        written.push("error_psd".to_string());
    }
    if let Some(run) = result.runs.iter().find(|r| r.key == "mpc") {
        if !run.solve_times_us.is_empty() {
            let times = &run.solve_times_us;
            let max = times.iter().copied().fold(1.0, f64::max);
            let bins = 40usize;
            let w = max / bins as f64;
            let mut counts = vec![0.0; bins];
            for t in times {
                counts[((t / w) as usize).min(bins - 1)] += 1.0;
            }
            let points: Vec<(f64, f64)> = counts
                .iter()
                .enumerate()
                .flat_map(|(i, c)| [(i as f64 * w, *c), ((i + 1) as f64 * w, *c)])
                .collect();
            let fig = Figure {
                title: format!("{}: MPC QP solve times", result.name),
                x_label: "solve time (us)".into(),
                panels: vec![(
                    "count".into(),
                    vec![Series {
                        name: "mpc".into(),
                        points,
                        dashed: false,
                        markers: false,
                        front: Vec::new(),
                    }],
                )],
                band: None,
                log_y: false,
            };
            save(dir, "solve_times", &fig)?;
            written.push("solve_times".to_string());
        }
    }
    Ok(written)
}

/// The sweep figure: tremor-band reduction (dB) against AC-RMS wrist torque, per axis.
pub fn write_sweep(dir: &Path, name: &str, points: &[sim::sweep::SweepPoint]) -> Result<()> {
    let panels = (0..2)
        .map(|a| {
            let family = |f: &str| {
                let points: Vec<(f64, f64)> = points
                    .iter()
                    .filter(|p| p.family == f)
                    .map(|p| (p.ac_rms_torque[a], p.reduction_db[a]))
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .collect();
                Series {
                    name: format!("{f} (line: its front)"),
                    front: sim::sweep::front(&points),
                    points,
                    dashed: false,
                    markers: true,
                }
            };
            (
                format!("{} band power vs passive (dB)", ["RUD", "FE"][a]),
                sim::sweep::FAMILIES.iter().map(|f| family(f)).collect(),
            )
        })
        .collect();
    let fig = Figure {
        title: format!("{name}: tremor suppression against effort (PD gains, MPC weights swept)"),
        x_label: "AC-RMS wrist torque (N m)".into(),
        panels,
        band: None,
        log_y: false,
    };
    save(dir, "sweep", &fig)
}

/// One figure of the wrist angles of several runs against the first run's reference (e.g. the
/// MPC on the forearm and on the forearm + TAWE model, as the paper's Fig. 4-5).
pub fn write_comparison(
    dir: &Path,
    stem: &str,
    title: &str,
    runs: &[(&str, &sim::Trace)],
) -> Result<()> {
    let axes = ["RUD", "FE"];
    let panels = (0..2)
        .map(|a| {
            let mut series: Vec<Series> = runs
                .iter()
                .map(|(label, tr)| Series {
                    name: label.to_string(),
                    points: tr.t.iter().zip(&tr.x).map(|(t, x)| (*t, x[a])).collect(),
                    dashed: false,
                    markers: false,
                    front: Vec::new(),
                })
                .collect();
            if let Some((_, tr)) = runs.first() {
                series.push(Series {
                    name: "reference".into(),
                    points: tr
                        .t
                        .iter()
                        .zip(&tr.x_ref)
                        .map(|(t, x)| (*t, x[a]))
                        .collect(),
                    dashed: true,
                    markers: false,
                    front: Vec::new(),
                });
            }
            (format!("{} (rad)", axes[a]), series)
        })
        .collect();
    save(
        dir,
        stem,
        &Figure {
            title: title.into(),
            x_label: "t (s)".into(),
            panels,
            band: None,
            log_y: false,
        },
    )
}

/// Named sets of values: (curve name, values).
pub type ValueSets = Vec<(String, Vec<f64>)>;

/// Empirical distribution functions: per panel (y label), one curve per named set of values,
/// the fraction of values at or below x (e.g. a Monte Carlo study's tremor-band reductions).
pub fn write_cdfs(
    dir: &Path,
    stem: &str,
    title: &str,
    x_label: &str,
    panels: Vec<(String, ValueSets)>,
) -> Result<()> {
    let panels = panels
        .into_iter()
        .map(|(label, sets)| {
            let series = sets
                .into_iter()
                .map(|(name, mut values)| {
                    values.retain(|v| v.is_finite());
                    values.sort_by(f64::total_cmp);
                    let n = values.len().max(1) as f64;
                    Series {
                        name,
                        points: values
                            .iter()
                            .enumerate()
                            .map(|(i, v)| (*v, (i + 1) as f64 / n))
                            .collect(),
                        dashed: false,
                        markers: false,
                        front: Vec::new(),
                    }
                })
                .collect();
            (label, series)
        })
        .collect();
    let fig = Figure {
        title: title.into(),
        x_label: x_label.into(),
        panels,
        band: None,
        log_y: false,
    };
    save(dir, stem, &fig)
}
