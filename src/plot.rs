//! PNG plots of an hf run: injection pressure with AE against time, and a crack map with the
//! particles and the microcracks coloured by mode and contact type. Text uses DejaVu Sans,
//! shipped in `assets/fonts` (free licence, `assets/fonts/DejaVu-LICENSE`), registered from
//! bytes so that no system font is needed.

use crate::error::{Error, Result};
use crate::model::{ContactType, CrackMode, Kind};
use crate::scenes::Hf;
use crate::simulation::Simulation;
use plotters::prelude::*;
use std::path::Path;

static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

fn register() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

fn err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Data {
        path: path.display().to_string(),
        what: format!("plot: {e}"),
    }
}

/// Injection pressure (MPa, line) and AE counts per window (bars, right axis) against time.
pub fn pressure_ae(path: &Path, h: &Hf) -> Result<()> {
    register();
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let t_end = h
        .series
        .last()
        .map(|p| p.time_s)
        .unwrap_or(0.0)
        .max(h.cfg.ae_window);
    let (mut pmin, mut pmax) = (0.0f64, 0.0f64);
    for p in &h.series {
        pmin = pmin.min(p.injection_pressure_pa / 1e6);
        pmax = pmax.max(p.injection_pressure_pa / 1e6);
    }
    if pmax - pmin <= 0.0 {
        pmax = pmin + 1.0;
    }
    let ae_max = h.ae.iter().copied().max().unwrap_or(0).max(1) as f64 * 1.1;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Injection pressure and acoustic emission",
            ("sans-serif", 26),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .right_y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end * 1e3, pmin..pmax * 1.05)
        .map_err(|e| err(path, e))?
        .set_secondary_coord(0.0..t_end * 1e3, 0.0..ae_max);
    chart
        .configure_mesh()
        .x_desc("injection time (ms)")
        .y_desc("injection pressure (MPa)")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(|e| err(path, e))?;
    chart
        .configure_secondary_axes()
        .y_desc(format!("AE per {:.1} ms", h.cfg.ae_window * 1e3))
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(|e| err(path, e))?;
    let w = h.cfg.ae_window * 1e3;
    chart
        .draw_secondary_series(h.ae.iter().enumerate().map(|(k, &n)| {
            Rectangle::new(
                [(k as f64 * w, 0.0), ((k + 1) as f64 * w, n as f64)],
                RGBColor(255, 160, 60).mix(0.6).filled(),
            )
        }))
        .map_err(|e| err(path, e))?;
    chart
        .draw_series(LineSeries::new(
            h.series
                .iter()
                .map(|p| (p.time_s * 1e3, p.injection_pressure_pa / 1e6)),
            BLUE.stroke_width(2),
        ))
        .map_err(|e| err(path, e))?;
    // breakdown: a vertical line at the time of Pb, labelled
    if let (Some(tb), Some(pb)) = (h.breakdown_time, h.breakdown_pressure) {
        let red = RGBColor(200, 0, 0);
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(tb * 1e3, pmin), (tb * 1e3, pmax * 1.05)],
                red.stroke_width(2),
            )))
            .map_err(|e| err(path, e))?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!(
                    "| breakdown at {:.3} ms, Pb = {:.3} MPa",
                    tb * 1e3,
                    pb / 1e6
                ),
                (t_end * 0.02e3, pmax * 1.03),
                ("sans-serif", 16).into_font().color(&red),
            )))
            .map_err(|e| err(path, e))?;
    }
    root.present().map_err(|e| err(path, e))
}

/// Colour of a value in [0, 1] on a blue-white-red scale.
fn diverging(v: f64) -> RGBColor {
    let v = v.clamp(0.0, 1.0);
    let lerp = |a: f64, b: f64, t: f64| (a + (b - a) * t) as u8;
    if v < 0.5 {
        let t = v / 0.5;
        RGBColor(lerp(40.0, 255.0, t), lerp(80.0, 255.0, t), 255)
    } else {
        let t = (v - 0.5) / 0.5;
        RGBColor(255, lerp(255.0, 30.0, t), lerp(255.0, 30.0, t))
    }
}

/// Force chains and the pore-pressure field at the current state of an hf run: every pore
/// domain filled by its pressure (blue 0 to red at the largest; drained domains pale grey),
/// every contact a black line between the centres with a width proportional to its force,
/// and the fluid-pressure force on each particle as a green arrow.
pub fn force_chains(path: &Path, sim: &Simulation, h: &Hf) -> Result<()> {
    register();
    let w = &sim.world;
    let (x0, x1, y0, y1) = wall_box(w);
    let px = 1000u32;
    let scale = (px as f64 - 100.0) / (x1 - x0);
    let py = ((y1 - y0) * scale) as u32 + 110;
    let root = BitMapBackend::new(path, (px, py)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let f = &h.fluid;
    let pmax = f
        .dom
        .pressure
        .iter()
        .zip(&f.dom.drained)
        .filter(|(_, d)| !**d)
        .map(|(p, _)| *p)
        .fold(0.0f64, f64::max)
        .max(1.0);
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "Force chains and pore pressure, t = {:.3} ms (red = {:.3} MPa)",
                h.time(w) * 1e3,
                pmax / 1e6
            ),
            ("sans-serif", 20),
        )
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(45)
        .build_cartesian_2d(x0 * 1e3..x1 * 1e3, y0 * 1e3..y1 * 1e3)
        .map_err(|e| err(path, e))?;
    map_axes(&mut chart, path)?;
    for d in 0..f.topo.domains() {
        let pts: Vec<(f64, f64)> = f
            .topo
            .entries_of(d)
            .iter()
            .map(|e| {
                let p = e.v.pos(w);
                (p.x * 1e3, p.y * 1e3)
            })
            .collect();
        let col = if f.dom.drained[d] {
            RGBColor(235, 235, 235)
        } else {
            diverging(0.5 + 0.5 * f.dom.pressure[d] / pmax)
        };
        chart
            .draw_series(std::iter::once(Polygon::new(pts, col.filled())))
            .map_err(|e| err(path, e))?;
    }
    let fmax = w
        .contacts
        .iter()
        .map(|c| c.force_j.norm())
        .fold(0.0f64, f64::max)
        .max(1e-30);
    for c in &w.contacts {
        let fc = c.force_j.norm();
        if fc <= 0.0 {
            continue;
        }
        let (a, b) = (w.p.pos[c.i as usize], w.p.pos[c.j as usize]);
        let width = (1.0 + 5.0 * fc / fmax) as u32;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(a.x * 1e3, a.y * 1e3), (b.x * 1e3, b.y * 1e3)],
                BLACK.mix(0.8).stroke_width(width),
            )))
            .map_err(|e| err(path, e))?;
    }
    // the fluid-pressure force on each particle (the external load the fluid stage set)
    let ext = &w.p.ext_force;
    let emax = ext.iter().map(|e| e.norm()).fold(0.0f64, f64::max);
    if emax > 0.0 {
        let len = 0.6 * w.p.radius.iter().cloned().fold(0.0f64, f64::max) / emax;
        for (i, e) in ext.iter().enumerate() {
            if e.norm() < 0.05 * emax {
                continue;
            }
            let a = w.p.pos[i];
            let b = a + *e * len;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(a.x * 1e3, a.y * 1e3), (b.x * 1e3, b.y * 1e3)],
                    RGBColor(0, 150, 0).stroke_width(2),
                )))
                .map_err(|e| err(path, e))?;
        }
    }
    root.present().map_err(|e| err(path, e))
}

/// The box the walls enclose, (x0, x1, y0, y1) in metres.
fn wall_box(w: &crate::engine::World) -> (f64, f64, f64, f64) {
    (
        w.walls[0].pos,
        w.walls[1].pos,
        w.walls[2].pos,
        w.walls[3].pos,
    )
}

/// The x and y axes in mm, without a mesh, of a map of the sample.
fn map_axes<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    path: &Path,
) -> Result<()> {
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (mm)")
        .y_desc("y (mm)")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| err(path, e))
}

fn crack_colour(mode: CrackMode, t: ContactType) -> RGBColor {
    match (mode, t) {
        (CrackMode::Tensile, ContactType::SS) => RGBColor(220, 20, 20),
        (CrackMode::Tensile, ContactType::SH) => RGBColor(255, 140, 0),
        (CrackMode::Tensile, ContactType::HH) => RGBColor(200, 0, 200),
        (CrackMode::Shear, ContactType::SS) => RGBColor(20, 40, 220),
        (CrackMode::Shear, ContactType::SH) => RGBColor(0, 170, 200),
        (CrackMode::Shear, ContactType::HH) => RGBColor(0, 150, 40),
    }
}

/// The particles (sediment grey, hydrate pale blue) and the microcracks of the run as
/// segments of their length and orientation, coloured by mode and contact type.
pub fn crack_map(path: &Path, sim: &Simulation) -> Result<()> {
    register();
    let w = &sim.world;
    let (x0, x1, y0, y1) = wall_box(w);
    let px = 900u32;
    let plot_w = px as f64 - 100.0;
    let scale = plot_w / (x1 - x0);
    let py = ((y1 - y0) * scale) as u32 + 100;
    let root = BitMapBackend::new(path, (px + 220, py)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let (left, right) = root.split_horizontally(px);
    let mut chart = ChartBuilder::on(&left)
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(50)
        .build_cartesian_2d(x0 * 1e3..x1 * 1e3, y0 * 1e3..y1 * 1e3)
        .map_err(|e| err(path, e))?;
    map_axes(&mut chart, path)?;
    let area_w = chart.plotting_area().dim_in_pixel().0 as f64;
    let s = area_w / ((x1 - x0) * 1e3);
    chart
        .draw_series((0..w.p.len()).map(|i| {
            let c = w.p.pos[i];
            let r = (w.p.radius[i] * 1e3 * s).max(1.0) as i32;
            let col = if w.p.kind[i] == Kind::Hydrate {
                RGBColor(170, 205, 240)
            } else {
                RGBColor(185, 185, 185)
            };
            Circle::new((c.x * 1e3, c.y * 1e3), r, col.filled())
        }))
        .map_err(|e| err(path, e))?;
    // the cracks apart from the fracture grown from the hole (hf), ringed
    let apart: Vec<usize> = match &sim.scene {
        crate::scenes::SceneState::Hf(h) => h.trace.apart().collect(),
        _ => Vec::new(),
    };
    let ring = (0.6 * 0.2e-3 * 1e3 * s).max(5.0) as i32;
    for (k, rec) in sim.monitor.records.iter().enumerate() {
        if apart.contains(&k) {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (rec.x * 1e3, rec.y * 1e3),
                    ring,
                    BLACK.stroke_width(2),
                )))
                .map_err(|e| err(path, e))?;
        }
        let a = rec.orientation_deg.to_radians();
        let (dx, dy) = (0.5 * rec.length * a.cos(), 0.5 * rec.length * a.sin());
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![
                    ((rec.x - dx) * 1e3, (rec.y - dy) * 1e3),
                    ((rec.x + dx) * 1e3, (rec.y + dy) * 1e3),
                ],
                crack_colour(rec.mode, rec.contact_type).stroke_width(3),
            )))
            .map_err(|e| err(path, e))?;
    }
    // legend
    let items = [
        (CrackMode::Tensile, ContactType::SS, "tensile s_s"),
        (CrackMode::Tensile, ContactType::SH, "tensile s_h"),
        (CrackMode::Tensile, ContactType::HH, "tensile h_h"),
        (CrackMode::Shear, ContactType::SS, "shear s_s"),
        (CrackMode::Shear, ContactType::SH, "shear s_h"),
        (CrackMode::Shear, ContactType::HH, "shear h_h"),
    ];
    for (k, (m, t, label)) in items.iter().enumerate() {
        let y = 40 + 28 * k as i32;
        right
            .draw(&PathElement::new(
                vec![(10, y), (40, y)],
                crack_colour(*m, *t).stroke_width(4),
            ))
            .map_err(|e| err(path, e))?;
        right
            .draw(&Text::new(*label, (50, y - 8), ("sans-serif", 16)))
            .map_err(|e| err(path, e))?;
    }
    let n = sim.monitor.records.len();
    right
        .draw(&Text::new(
            format!("{n} microcracks"),
            (10, 40 + 28 * 7),
            ("sans-serif", 16),
        ))
        .map_err(|e| err(path, e))?;
    if !apart.is_empty() {
        let y = 40 + 28 * 8;
        right
            .draw(&Circle::new((25, y), 8, BLACK.stroke_width(2)))
            .map_err(|e| err(path, e))?;
        right
            .draw(&Text::new(
                format!("{} apart from the", apart.len()),
                (40, y - 8),
                ("sans-serif", 16),
            ))
            .map_err(|e| err(path, e))?;
        right
            .draw(&Text::new(
                "fracture from the hole",
                (40, y + 10),
                ("sans-serif", 16),
            ))
            .map_err(|e| err(path, e))?;
    }
    root.present().map_err(|e| err(path, e))
}

/// A study's breakdown pressures (and peak pressures of runs that did not break down, hollow)
/// against the varied quantity, beside the classical Kirsch value of each point and the fit
/// `a*exp(b*x)` when given.
pub fn study(
    path: &Path,
    x_label: &str,
    pts: &[(f64, Option<f64>, f64, f64)],
    fit: Option<(f64, f64)>,
) -> Result<()> {
    register();
    // pts: (x, Pb, peak pressure, Kirsch) in Pa
    let root = BitMapBackend::new(path, (900, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let (mut xmin, mut xmax, mut ymax) = (f64::MAX, f64::MIN, 0.0f64);
    for p in pts {
        xmin = xmin.min(p.0);
        xmax = xmax.max(p.0);
        ymax = ymax.max(p.1.unwrap_or(p.2)).max(p.3);
    }
    if pts.is_empty() {
        (xmin, xmax, ymax) = (0.0, 1.0, 1e6);
    }
    let pad = 0.08 * (xmax - xmin).max(1e-30 + xmax.abs() * 0.1);
    let mut chart = ChartBuilder::on(&root)
        .caption("Breakdown pressure", ("sans-serif", 24))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(xmin - pad..xmax + pad, 0.0..ymax / 1e6 * 1.15)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc("pressure (MPa)")
        .label_style(("sans-serif", 16))
        .draw()
        .map_err(|e| err(path, e))?;
    chart
        .draw_series(
            pts.iter()
                .filter_map(|p| p.1.map(|pb| Circle::new((p.0, pb / 1e6), 6, BLUE.filled()))),
        )
        .map_err(|e| err(path, e))?
        .label("Pb (model)")
        .legend(|(x, y)| Circle::new((x, y), 5, BLUE.filled()));
    chart
        .draw_series(
            pts.iter()
                .filter(|p| p.1.is_none())
                .map(|p| Circle::new((p.0, p.2 / 1e6), 6, BLUE.stroke_width(2))),
        )
        .map_err(|e| err(path, e))?
        .label("peak pressure, no breakdown")
        .legend(|(x, y)| Circle::new((x, y), 5, BLUE.stroke_width(2)));
    chart
        .draw_series(
            pts.iter()
                .map(|p| TriangleMarker::new((p.0, p.3 / 1e6), 7, RED.filled())),
        )
        .map_err(|e| err(path, e))?
        .label("Kirsch: sigma_t - sigma_1 + 3 sigma_2")
        .legend(|(x, y)| TriangleMarker::new((x, y), 6, RED.filled()));
    if let Some((a, b)) = fit {
        let n = 50;
        chart
            .draw_series(LineSeries::new(
                (0..=n).map(|k| {
                    let x = xmin + (xmax - xmin) * k as f64 / n as f64;
                    (x, a * (b * x).exp() / 1e6)
                }),
                BLUE.stroke_width(1),
            ))
            .map_err(|e| err(path, e))?
            .label(format!("fit {:.3} MPa * exp({:.3} x)", a / 1e6, b))
            .legend(|(x, y)| PathElement::new(vec![(x - 10, y), (x + 10, y)], BLUE));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::UpperLeft)
        .draw()
        .map_err(|e| err(path, e))?;
    root.present().map_err(|e| err(path, e))
}

/// The accuracy benchmark's Pareto plot: CPU time per run (log) against the breakdown
/// pressure's error, one series per saturation, the front of each saturation joined and
/// labelled with the presets, and the reference ensemble's spread of a difference of means as a
/// dashed line per saturation.
pub fn pareto(path: &Path, r: &crate::bench::accuracy::Report) -> Result<()> {
    use crate::bench::accuracy::pareto_front;
    register();
    let root = BitMapBackend::new(path, (1100, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let pts: Vec<_> = r
        .points
        .iter()
        .filter(|p| p.cpu_time_mean_s.is_finite() && p.breakdown_pressure_error.is_finite())
        .collect();
    let (mut cmin, mut cmax, mut emax, mut spread) = (f64::MAX, f64::MIN, 1.0f64, 0.0f64);
    for p in &pts {
        cmin = cmin.min(p.cpu_time_mean_s);
        cmax = cmax.max(p.cpu_time_mean_s);
        emax = emax.max(100.0 * p.breakdown_pressure_error.abs());
    }
    for s in &r.spread {
        spread = spread.max(100.0 * s.breakdown_pressure_difference);
    }
    emax = emax.max(spread);
    // an outlier far above the spread (a knob's point that fails outright) would squash the
    // rest into the bottom of the plot: such points are drawn at the top edge, as triangles,
    // with their error in the label
    let top = (3.0 * spread).max(10.0);
    let emax = emax.min(top);
    let clip = |e: f64| e.min(top);
    if pts.is_empty() {
        (cmin, cmax) = (1.0, 10.0);
    }
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "Accuracy benchmark: cost against breakdown-pressure error",
            ("sans-serif", 22),
        )
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(60)
        .build_cartesian_2d((cmin / 1.5..cmax * 2.5).log_scale(), 0.0..emax * 1.15)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("CPU time per run (s, one thread)")
        .y_desc("|ensemble-mean Pb - reference| / reference (%)")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| err(path, e))?;
    let colours = [BLUE, RED, GREEN, MAGENTA];
    for (k, s) in r.spread.iter().enumerate() {
        let c = colours[k % colours.len()];
        let of: Vec<_> = pts
            .iter()
            .filter(|p| p.hydrate_saturation == s.hydrate_saturation)
            .collect();
        let on_scale = |p: &crate::bench::accuracy::PointStats| {
            100.0 * p.breakdown_pressure_error.abs() <= top
        };
        chart
            .draw_series(of.iter().filter(|p| on_scale(p)).map(|p| {
                Circle::new(
                    (p.cpu_time_mean_s, 100.0 * p.breakdown_pressure_error.abs()),
                    6,
                    c.filled(),
                )
            }))
            .map_err(|e| err(path, e))?
            .label(format!("Sh = {}", s.hydrate_saturation))
            .legend(move |(x, y)| Circle::new((x, y), 5, c.filled()));
        chart
            .draw_series(
                of.iter()
                    .filter(|p| !on_scale(p))
                    .map(|p| TriangleMarker::new((p.cpu_time_mean_s, top), 8, c.filled())),
            )
            .map_err(|e| err(path, e))?;
        let ce: Vec<(f64, f64)> = of
            .iter()
            .map(|p| (p.cpu_time_mean_s, p.breakdown_pressure_error.abs()))
            .collect();
        let front_idx = pareto_front(&ce);
        // labels on the front's points and the presets only (the rest are in the table),
        // set off to the right of the marker
        let labelled: Vec<(String, (f64, f64))> = of
            .iter()
            .enumerate()
            .filter(|(i, p)| front_idx.contains(i) || p.preset.is_some())
            .map(|(_, p)| {
                let e = 100.0 * p.breakdown_pressure_error.abs();
                let mut text = match &p.preset {
                    Some(q) if *q != p.point => format!("{q} ({})", p.point),
                    _ => p.point.clone(),
                };
                if e > top {
                    text += &format!(": {e:.0} %, off the scale");
                }
                (text, (p.cpu_time_mean_s, clip(e)))
            })
            .collect();
        chart
            .draw_series(labelled.into_iter().map(|(text, at)| {
                EmptyElement::at(at)
                    + Text::new(text, (9, -14), ("sans-serif", 13).into_font().color(&c))
            }))
            .map_err(|e| err(path, e))?;
        let mut front: Vec<(f64, f64)> = front_idx
            .into_iter()
            .map(|i| (ce[i].0, clip(100.0 * ce[i].1)))
            .collect();
        front.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
        chart
            .draw_series(LineSeries::new(front, c.stroke_width(1)))
            .map_err(|e| err(path, e))?;
        let d = 100.0 * s.breakdown_pressure_difference;
        chart
            .draw_series(DashedLineSeries::new(
                vec![(cmin / 1.5, d), (cmax * 2.5, d)],
                6,
                4,
                c.mix(0.6).stroke_width(1),
            ))
            .map_err(|e| err(path, e))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| err(path, e))?;
    root.present().map_err(|e| err(path, e))
}
