//! Hydraulic fracturing (SPEC sections 3 and 4): a consolidated sample with a central hole,
//! servo walls at (sigma_x, sigma_y), constant-rate injection into the hole domain of the
//! pore network. Records the injection pressure, cracks and AE from the start of injection,
//! detects breakdown and ends by the end rule of SPEC section 3.

use crate::engine::World;
use crate::error::Result;
use crate::fluid::Fluid;
use crate::math::Vec2;
use crate::monitor::{CrackCounts, CrackMonitor, CrackRecord};
use crate::params::{num, HfParams, Params};
use serde::{Deserialize, Serialize};

/// With a step factor of density scaling above 1, a breakdown fewer cycles than this into the
/// injection draws a warning (docs/accuracy.md, "A longer step for the paper's slow regime":
/// single runs moved by up to 0.6 % at about 7,000 cycles to breakdown, by up to 7 % at 400).
pub const STEP_FACTOR_MIN_CYCLES: u64 = 10_000;

/// A run that ends at t_max without a breakdown counts as levelled off when its injection
/// pressure rose by at most this fraction of its final value over the last quarter of the
/// injection ([`Hf::no_breakdown_warning`]).
pub const NO_BREAKDOWN_LEVEL: f64 = 0.05;

/// How a run that ended at t_max without a breakdown ended ([`no_breakdown_kind`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoBreakdown {
    /// The pressure was still rising: a longer run may break down.
    Rising,
    /// It fell, without cracks, far below the steady pressure the injection is headed for:
    /// the start-up of the injection.
    StartUp,
    /// It levelled off or fell far below that steady pressure after cracks, or levelled off
    /// there without cracks (through contacts the pressure opened): the fluid leaves by paths
    /// the pressure made, a yield without the sharp fall the breakdown flag asks.
    Yield,
    /// It levelled off or fell near or above the steady pressure: leak-off through the
    /// sediment.
    LeakOff,
}

/// The kind of a run's end without breakdown, from the rise of the injection pressure over
/// the last quarter of the injection (`rise`, Pa), its final value above the pore pressure
/// `p_end`, the steady radial Darcy pressure through the undisturbed sediment (`steady`,
/// above the pore pressure; None without drained walls or without a positive rate) and the
/// number of cracks. "Far below" is under half the steady pressure; "rising" is a
/// rise above [`NO_BREAKDOWN_LEVEL`] of the final value.
pub fn no_breakdown_kind(rise: f64, p_end: f64, steady: Option<f64>, cracks: u64) -> NoBreakdown {
    let level = NO_BREAKDOWN_LEVEL * p_end.abs();
    if rise > level {
        return NoBreakdown::Rising;
    }
    let far_below = steady.is_some_and(|p| p_end < 0.5 * p);
    match (far_below, cracks > 0, rise < -level) {
        (false, _, _) => NoBreakdown::LeakOff,
        (true, false, true) => NoBreakdown::StartUp,
        (true, _, _) => NoBreakdown::Yield,
    }
}

/// The injection pressure of steady radial Darcy flow `Q*mu*ln(R/a)/(2*pi*k)` from a hole of
/// radius `a` to a drained circle of radius `r` (`q` per metre of thickness, permeability `k`).
pub fn steady_radial_pressure(q: f64, mu: f64, k: f64, r: f64, a: f64) -> f64 {
    q * mu * (r / a).ln() / (2.0 * std::f64::consts::PI * k)
}

/// One row of timeseries.csv.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct HfPoint {
    /// Time since the start of injection (s).
    pub time_s: f64,
    pub injection_pressure_pa: f64,
    pub injected_volume_m3: f64,
    pub stored_volume_m3: f64,
    pub drained_volume_m3: f64,
    pub hole_volume_m3: f64,
    /// Mean radial displacement of the particles around the hole since injection began
    /// (outward positive).
    pub hole_wall_displacement_m: f64,
    pub cracks: CrackCounts,
    /// Cracks in the AE window containing this time, so far.
    pub ae: u64,
    /// Measured wall stresses (Pa).
    pub sigma_x_pa: f64,
    pub sigma_y_pa: f64,
    pub domains: usize,
}

/// Why a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndReason {
    /// The set time after breakdown elapsed.
    AfterBreakdown,
    /// The fracture grown from the hole (`hf.crack_link_distance`) reached the set fraction
    /// of the half-width.
    Extent,
    /// t_max was reached.
    TMax,
}

impl EndReason {
    /// The name `summary.json` gives it (serde's kebab-case), for `study.csv` too.
    pub fn name(self) -> &'static str {
        match self {
            EndReason::AfterBreakdown => "after-breakdown",
            EndReason::Extent => "extent",
            EndReason::TMax => "t-max",
        }
    }
}

/// The fracture grown from the hole, for the end rule: a microcrack belongs to it when it
/// lies within `near` of the hole centre (the hole radius and `hf.hole_crack_distance`) or
/// within `link` of a crack that belongs to it. Cracks are added in the order they form; one
/// that is not linked yet waits, and joins when a later crack links it. Positions are
/// relative to the hole centre.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FractureTrace {
    near: f64,
    link: f64,
    /// The cracks of the fracture.
    linked: Vec<Vec2>,
    /// The others, in the order they formed, with their index in the crack monitor's records.
    loose: Vec<(u32, Vec2)>,
    /// The largest distance from the hole centre of a crack of the fracture.
    pub extent: f64,
}

impl FractureTrace {
    pub fn new(near: f64, link: f64) -> Self {
        FractureTrace {
            near,
            link,
            linked: Vec::new(),
            loose: Vec::new(),
            extent: 0.0,
        }
    }

    /// Cracks of the fracture and cracks apart from it.
    pub fn counts(&self) -> (usize, usize) {
        (self.linked.len(), self.loose.len())
    }

    /// The cracks apart from the fracture, by their index in the crack monitor's records.
    pub fn apart(&self) -> impl Iterator<Item = usize> + '_ {
        self.loose.iter().map(|&(i, _)| i as usize)
    }

    /// Whether a crack at `d` from the hole centre lies at the hole (`near`): the breakdown
    /// rule's cracks at the hole, and where the fracture starts.
    pub fn at_hole(&self, d: Vec2) -> bool {
        d.norm() <= self.near
    }

    /// The trend of the fracture's cracks (degrees from x in [0, 180); None without any).
    pub fn orientation_deg(&self) -> Option<f64> {
        principal_axis_deg(self.linked.iter().copied())
    }

    /// Add the crack of record `index` at `d` from the hole centre.
    pub fn add(&mut self, index: u32, d: Vec2) {
        let l2 = self.link * self.link;
        let joins = self.at_hole(d) || self.linked.iter().any(|&c| (c - d).norm2() <= l2);
        if !joins {
            self.loose.push((index, d));
            return;
        }
        // the new crack, then every waiting one it links, directly or through another
        let mut stack = vec![d];
        while let Some(c) = stack.pop() {
            self.extent = self.extent.max(c.norm());
            self.linked.push(c);
            let mut k = 0;
            while k < self.loose.len() {
                if (self.loose[k].1 - c).norm2() <= l2 {
                    stack.push(self.loose.remove(k).1);
                } else {
                    k += 1;
                }
            }
        }
    }
}

/// Where the injection rate of each cycle comes from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum RateInput {
    /// `cfg.injection_rate` throughout.
    Constant,
    /// (injection time, rate) points, linearly interpolated, constant beyond the ends.
    Schedule(Vec<(f64, f64)>),
    /// `rate + slope*(t - t_ref)` (an FMI input with its derivative); it does not cross zero
    /// (a ramp down to zero stops there, whichever its sign).
    Linear { t_ref: f64, rate: f64, slope: f64 },
}

impl RateInput {
    /// The rate at injection time `t`.
    pub fn at(&self, t: f64, constant: f64) -> f64 {
        match self {
            RateInput::Constant => constant,
            RateInput::Schedule(pts) => interpolate(pts, t),
            RateInput::Linear { t_ref, rate, slope } => {
                let q = rate + slope * (t - t_ref);
                if *rate >= 0.0 {
                    q.max(0.0)
                } else {
                    q.min(0.0)
                }
            }
        }
    }
}

/// Piecewise-linear interpolation through `pts` (x increasing), constant beyond the ends.
pub fn interpolate(pts: &[(f64, f64)], t: f64) -> f64 {
    match pts {
        [] => 0.0,
        [only] => only.1,
        _ => {
            if t <= pts[0].0 {
                return pts[0].1;
            }
            let k = pts.partition_point(|p| p.0 <= t);
            if k >= pts.len() {
                return pts[pts.len() - 1].1;
            }
            let (a, b) = (pts[k - 1], pts[k]);
            a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
        }
    }
}

/// Servo targets that follow an FMI input with its derivative: sigma + slope*(t - t_ref)
/// for (sigma_x, sigma_y).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StressInput {
    pub t_ref: f64,
    pub sigma: [f64; 2],
    pub slope: [f64; 2],
}

/// The breakdown rule of one cycle (SPEC section 3): whether the flag turns at time `now`,
/// with the hole pressure `p` and its running maximum `peak`. The pressure must be more
/// than `drop` below the maximum, a crack must have formed at the hole, and with `hold` > 0
/// both must have held since `below_since` for at least `hold` (which this keeps: set on
/// the first cycle below, cleared on any cycle that is not).
pub fn breakdown_turns(
    drop: f64,
    hold: f64,
    peak: f64,
    p: f64,
    cracks_at_hole: bool,
    now: f64,
    below_since: &mut Option<f64>,
) -> bool {
    if cracks_at_hole && p < (1.0 - drop) * peak {
        let since = *below_since.get_or_insert(now);
        now - since >= hold
    } else {
        *below_since = None;
        false
    }
}

#[derive(Clone, Serialize, Deserialize)]
pub struct Hf {
    pub cfg: HfParams,
    pub fluid: Fluid,
    pub centre: Vec2,
    /// World time at the start of injection.
    pub t0: f64,
    pub peak_pressure: f64,
    pub peak_time: f64,
    /// The world's cycle count at the pressure maximum (the simulation's `steps_at_start`
    /// is the count at the start of injection).
    pub peak_steps: u64,
    pub breakdown: bool,
    pub breakdown_pressure: Option<f64>,
    pub breakdown_time: Option<f64>,
    /// World time at which the breakdown flag turned.
    pub detected_at: f64,
    /// The injected volume when the breakdown flag turned.
    injected_at_flag: f64,
    /// World time since which the pressure has been below the breakdown threshold
    /// (`hf.breakdown_hold`).
    below_since: Option<f64>,
    pub near_hole_cracks: u64,
    /// The largest distance of a microcrack from the hole centre (SPEC section 3).
    pub extent: f64,
    /// The fracture grown from the hole, whose extent the end rule follows.
    pub trace: FractureTrace,
    /// Microcracks per AE window since the start of injection.
    pub ae: Vec<u64>,
    pub series: Vec<HfPoint>,
    next_record: f64,
    seen: usize,
    pub finished: bool,
    pub end_reason: Option<EndReason>,
    half_width: f64,
    /// The particles bounding the hole domain at the start of injection, with their positions.
    pub ring: Vec<(u32, Vec2)>,
    /// The injection rate of each cycle.
    pub rate_input: RateInput,
    /// Boundary stresses set from outside (the FMU's inputs); None keeps the in-situ ones.
    pub stress_input: Option<StressInput>,
}

impl Hf {
    /// Build the fluid network on a consolidated sample with its hole already cut, and start
    /// the injection.
    pub fn setup(w: &mut World, params: &Params, sh: f64, prep: &mut CrackMonitor) -> Result<Self> {
        let cfg = params.hf.clone();
        let centre = crate::sample::box_centre(w);
        for (k, s) in [cfg.sigma_x, cfg.sigma_x, cfg.sigma_y, cfg.sigma_y]
            .into_iter()
            .enumerate()
        {
            w.walls[k].servo = Some(s);
        }
        // the quantile is this scene's knob, measured here (docs/accuracy.md); preparation
        // and the dry scenes keep the median
        w.ds_quantile = params.numerics.density_scaling_quantile;
        w.ds_step_factor = params.numerics.density_scaling_step_factor;
        w.set_density_scaling(cfg.density_scaling);
        // Injection starts from rest. The consolidation stops once the wall stresses and the
        // unbalanced-force ratio meet their tolerances, while the grains still follow the
        // servo walls' last motion; carried over, that motion moved the hole's ring 0.24 um
        // outward in the first 20 us of the 10 mm default and swung the hole pressure from
        // -315 to +65 kPa before any water had arrived. From rest, the remaining force
        // imbalance moves it by about 20 nm (-26 kPa at most).
        w.bring_to_rest();
        w.refresh_contact_forces();
        // a bond that fails at the positions the consolidation left is preparation damage
        prep.take_failures(w);
        let rate_input = if cfg.rate_schedule.is_empty() {
            RateInput::Constant
        } else {
            RateInput::Schedule(cfg.rate_schedule.clone())
        };
        let q0 = rate_input.at(0.0, cfg.injection_rate);
        let fluid = Fluid::new(w, &params.fluid, sh, Some(centre), q0)?;
        fluid.load(w);
        let mut ring: Vec<(u32, Vec2)> = Vec::new();
        if let Some(hd) = fluid.topo.hole {
            for e in fluid.topo.entries_of(hd as usize) {
                if let crate::fluid::network::Vert::Particle(i) = e.v {
                    if !ring.iter().any(|r| r.0 == i) {
                        ring.push((i, w.p.pos[i as usize]));
                    }
                }
            }
        }
        // Under density scaling the step is raised to a quantile of the grains' own critical
        // steps at every neighbour rebuild. Held at most at its start value: at quantile 1 it
        // is the slowest grain's, and after breakdown a grain left with one soft contact
        // lengthened it five-fold in one 10 mm run (and every grain's inertia 25-fold).
        w.ds_step_cap = w.update_time_step();
        let half_width =
            0.5 * (w.walls[1].pos - w.walls[0].pos).min(w.walls[3].pos - w.walls[2].pos);
        Ok(Hf {
            fluid,
            centre,
            t0: w.time,
            peak_pressure: f64::MIN,
            peak_time: 0.0,
            peak_steps: w.steps,
            breakdown: false,
            breakdown_pressure: None,
            breakdown_time: None,
            detected_at: 0.0,
            injected_at_flag: 0.0,
            below_since: None,
            near_hole_cracks: 0,
            extent: 0.0,
            trace: FractureTrace::new(
                cfg.hole_radius + cfg.hole_crack_distance,
                cfg.crack_link_distance,
            ),
            ae: Vec::new(),
            series: Vec::new(),
            next_record: 0.0,
            seen: 0,
            finished: false,
            end_reason: None,
            half_width,
            ring,
            rate_input,
            stress_input: None,
            cfg,
        })
    }

    /// Mean radial displacement (outward positive) of the hole's ring of particles since the
    /// start of injection, and the ring's mean centre distance from the hole centre then.
    pub fn hole_wall_displacement(&self, w: &World) -> (f64, f64) {
        let (mut u, mut r0, mut n) = (0.0, 0.0, 0usize);
        for &(i, x0) in &self.ring {
            if (i as usize) < w.p.len() {
                let d0 = x0 - self.centre;
                let dist = d0.norm();
                let er = d0 * (1.0 / dist);
                u += (w.p.pos[i as usize] - x0).dot(er);
                r0 += dist;
                n += 1;
            }
        }
        if n == 0 {
            (0.0, 0.0)
        } else {
            (u / n as f64, r0 / n as f64)
        }
    }

    /// Injection time so far (s).
    pub fn time(&self, w: &World) -> f64 {
        w.time - self.t0
    }

    /// The warning for a breakdown that came too few cycles into the injection (`n`, to the
    /// pressure maximum) for the run's step factor of density scaling
    /// (`numerics.density_scaling_step_factor` above 1): below [`STEP_FACTOR_MIN_CYCLES`] the
    /// longer step was measured to move the breakdown pressure.
    pub fn step_factor_warning(&self, w: &World, n: u64) -> Option<String> {
        let f = w.ds_step_factor;
        (self.breakdown && f > 1.0 && n < STEP_FACTOR_MIN_CYCLES).then(|| {
            format!(
                "numerics.density_scaling_step_factor = {f}: the breakdown pressure came {n} \
                 cycles into the injection, fewer than the {STEP_FACTOR_MIN_CYCLES} below which \
                 a longer step was measured to move it (single runs by up to 0.6 % at 7000 \
                 cycles and up to 7 % at 400; docs/accuracy.md); run it again with a smaller \
                 factor (1 for an injection this fast)"
            )
        })
    }

    /// Why a run that ended at t_max has no breakdown, for its summary's warnings (`sh` the
    /// sample's measured saturation). The injection pressure over the last quarter of the
    /// injection (from the time series), against the steady radial Darcy pressure through the
    /// undisturbed sediment, `Q*mu*ln(R/a)/(2*pi*k)` with k the Tokyo target `k0*(1 - Sh)^N`,
    /// R the half-width and a the hole radius (with drained walls and a positive rate; an
    /// estimate, as the network's apertures follow the effective stress, docs/fluid.md),
    /// sorts the end into the four kinds of [`no_breakdown_kind`]: still rising, start-up,
    /// yield, leak-off. Pressures are compared above the pore pressure p0.
    pub fn no_breakdown_warning(&self, w: &World, sh: f64) -> Option<String> {
        if self.breakdown || self.end_reason != Some(EndReason::TMax) {
            return None;
        }
        let t = self.time(w);
        let last = self.series.last()?;
        let quarter = self.series.iter().rev().find(|q| q.time_s <= 0.75 * t)?;
        let span = last.time_s - quarter.time_s;
        if span.is_nan() || span <= 0.0 {
            return None;
        }
        let (p1, p_quarter) = (last.injection_pressure_pa, quarter.injection_pressure_pa);
        let rise = p1 - p_quarter;
        let mpa = |p: f64| {
            if p.abs() < 1e5 {
                format!("{:.2} kPa", p / 1e3)
            } else {
                format!("{:.4} MPa", p / 1e6)
            }
        };
        // an estimate, to three significant digits
        let about = |p: f64| {
            let (v, unit) = if p.abs() < 1e5 {
                (p / 1e3, "kPa")
            } else {
                (p / 1e6, "MPa")
            };
            if v == 0.0 || !v.is_finite() {
                return format!("{v} {unit}");
            }
            let digits = (2 - v.abs().log10().floor() as i32).clamp(0, 6) as usize;
            format!("{v:.digits$} {unit}")
        };
        // a t_max lowered below the time reached (resume --t-max) ended the run later
        let reached = if t > self.cfg.t_max + w.dt {
            format!(", ended at t = {} s", num(t))
        } else {
            String::new()
        };
        let head = format!(
            "no breakdown by hf.t_max = {} s{reached} (peak injection pressure {}, {} at the \
             end, {} cracks)",
            self.cfg.t_max,
            mpa(self.peak_pressure),
            mpa(p1),
            last.cracks.total
        );
        let f = &self.fluid.params;
        // steady radial Darcy flow through the undisturbed sediment to drained walls
        let steady = (f.boundary == crate::params::FarBoundary::Drained && self.fluid.rate > 0.0)
            .then(|| {
                let k = f.k0 * (1.0 - sh).max(0.0).powf(f.tokyo_exponent);
                let p = steady_radial_pressure(
                    self.fluid.rate,
                    f.viscosity,
                    k,
                    self.half_width,
                    self.cfg.hole_radius,
                );
                (k, p)
            });
        let darcy = steady.map_or(String::new(), |(k, p)| {
            format!(
                "steady radial flow through the undisturbed sediment (k = k0*(1 - Sh)^{} = \
                 {k:.3e} m^2) to the drained walls needs about {} at this rate",
                f.tokyo_exponent,
                about(p)
            )
        });
        // above the pore pressure, as the steady pressure is
        let excess = p1 - f.p0;
        let change = 100.0 * rise / excess.abs().max(f64::MIN_POSITIVE);
        let cracks = last.cracks.total;
        let kind = no_breakdown_kind(rise, excess, steady.map(|(_, p)| p), cracks);
        let falling = rise < -NO_BREAKDOWN_LEVEL * excess.abs();
        let how = if falling {
            format!("fell by {:.1} %", -change)
        } else {
            format!("levelled off ({change:+.1} %)")
        };
        let drop = 100.0 * self.cfg.breakdown_drop;
        Some(match kind {
            NoBreakdown::Rising => format!(
                "{head}: the pressure was still rising, by {:.3} MPa/s over the last quarter of \
                 the injection; a longer hf.t_max may reach a breakdown",
                rise / span / 1e6
            ),
            NoBreakdown::StartUp => format!(
                "{head}: the pressure {how} over the last quarter of the injection, but it is \
                 still far below where the injection is headed ({darcy}); a longer hf.t_max \
                 may reach a breakdown"
            ),
            NoBreakdown::Yield => {
                let paths = if cracks > 0 {
                    format!("its {cracks} cracks and the contacts the pressure has opened")
                } else {
                    "the contacts the pressure has opened (their apertures grow as the \
                     effective stress falls)"
                        .to_string()
                };
                let (k, p) = steady.unwrap_or_default();
                format!(
                    "{head}: the pressure {how} over the last quarter of the injection, far \
                     below the {} that steady radial flow through the undisturbed sediment \
                     (k = k0*(1 - Sh)^{} = {k:.3e} m^2) to the drained walls would need at \
                     this rate, so the fluid leaves the hole through {paths}: the sample \
                     yields without the fall of hf.breakdown_drop = {drop} % below the maximum \
                     that the breakdown flag asks. The peak pressure is where it yielded; a \
                     longer hf.t_max may still turn the flag (docs/studies.md)",
                    about(p),
                    f.tokyo_exponent
                )
            }
            NoBreakdown::LeakOff => {
                let pace = if falling {
                    "faster than"
                } else {
                    "about as fast as"
                };
                let trend = format!(
                    "the pressure {how} over the last quarter of the injection, so the fluid \
                     leaves the hole {pace} it is injected"
                );
                let drain = if darcy.is_empty() {
                    String::new()
                } else {
                    format!("; {darcy}")
                };
                let flag = if cracks > 0 {
                    format!(
                        " (the flag asks the pressure to fall hf.breakdown_drop = {drop} % \
                         below its maximum after cracks at the hole)"
                    )
                } else {
                    String::new()
                };
                format!(
                    "{head}: {trend}{drain}. A breakdown{flag} needs a tighter sediment \
                     (fluid.k0) or a faster injection (hf.injection_rate); at the paper's rate \
                     the 10 mm sample breaks down with fluid.k0 = 1e-18 (the paper's \
                     configuration, examples/paper_tight_step10.toml; docs/studies.md); \
                     docs/fluid.md, \"What the default scene does\""
                )
            }
        })
    }

    /// The end rule's part after breakdown: how much has passed since the flag and how much
    /// must, as time, or, with `after_breakdown_volume`, as volume injected.
    fn past_breakdown(&self, w: &World) -> (f64, f64) {
        if self.cfg.after_breakdown_volume > 0.0 {
            (
                self.fluid.injected - self.injected_at_flag,
                self.cfg.after_breakdown_volume,
            )
        } else {
            (w.time - self.detected_at, self.cfg.after_breakdown)
        }
    }

    /// The extent the end rule follows: the fracture grown from the hole's, or with
    /// `crack_link_distance` = 0 the farthest crack's.
    fn end_rule_extent(&self) -> f64 {
        if self.cfg.crack_link_distance > 0.0 {
            self.trace.extent
        } else {
            self.extent
        }
    }

    fn past_breakdown_done(&self, w: &World) -> bool {
        let (done, due) = self.past_breakdown(w);
        done >= due
    }

    pub fn progress(&self, w: &World) -> f64 {
        if self.finished {
            return 1.0;
        }
        let t = self.time(w);
        let by_time = t / self.cfg.t_max;
        let by_extent = self.end_rule_extent() / (self.cfg.extent_fraction * self.half_width);
        let by_breakdown = if self.breakdown {
            let (done, due) = self.past_breakdown(w);
            0.5 + 0.5 * done / due.max(1e-30)
        } else {
            0.0
        };
        by_time.max(by_extent).max(by_breakdown).min(0.999)
    }

    fn point(&self, w: &World, mon: &CrackMonitor) -> HfPoint {
        let t = self.time(w);
        let win = (t / self.cfg.ae_window) as usize;
        HfPoint {
            time_s: t,
            injection_pressure_pa: self.fluid.hole_pressure(),
            injected_volume_m3: self.fluid.injected,
            stored_volume_m3: self.fluid.stored(),
            drained_volume_m3: self.fluid.drained,
            hole_volume_m3: self.fluid.hole_volume(),
            hole_wall_displacement_m: self.hole_wall_displacement(w).0,
            cracks: mon.counts.clone(),
            ae: self.ae.get(win).copied().unwrap_or(0),
            sigma_x_pa: 0.5 * (w.wall_stress(0) + w.wall_stress(1)),
            sigma_y_pa: 0.5 * (w.wall_stress(2) + w.wall_stress(3)),
            domains: self.fluid.dom.len(),
        }
    }

    /// The last row of the time series, at the end: not written again when the cycle that
    /// ended the run has just written its record row (the same time, the same values).
    fn push_final_point(&mut self, w: &World, mon: &CrackMonitor) {
        let pt = self.point(w, mon);
        if self.series.last().map(|q| q.time_s) != Some(pt.time_s) {
            self.series.push(pt);
        }
    }

    /// Advance by up to `n` cycles, and not past the cycle boundary nearest to injection
    /// time `until` (a cycle is taken while its midpoint is at or before `until`; cycles
    /// are never shortened, so where a caller stops does not change the step grid).
    pub fn advance(
        &mut self,
        w: &mut World,
        mon: &mut CrackMonitor,
        n: u64,
        until: f64,
    ) -> Result<bool> {
        // the cycle's passes on the world's team (made once, kept across calls)
        w.ensure_team();
        if !self.finished && n > 0 && self.time(w) >= self.cfg.t_max {
            // a t_max lowered to or below the time reached (a resume with an earlier
            // --t-max): the run ends here, without another cycle (a run's own cycles end
            // it at the first one past t_max, below)
            self.end_reason = Some(EndReason::TMax);
            self.finished = true;
            self.push_final_point(w, mon);
            return Ok(true);
        }
        for _ in 0..n {
            if self.finished || self.time(w) + 0.5 * w.dt > until {
                break;
            }
            let q = self.rate_input.at(self.time(w), self.cfg.injection_rate);
            if q != self.fluid.rate {
                self.fluid.set_rate(q);
            }
            if let Some(si) = &self.stress_input {
                let t = self.time(w);
                for (k, wall) in w.walls.iter_mut().enumerate() {
                    let a = k / 2;
                    wall.servo = Some((si.sigma[a] + si.slope[a] * (t - si.t_ref)).max(0.0));
                }
            }
            w.prepare();
            let dt = w.dt;
            if rayon::current_num_threads() > 1 {
                // the contact pass beside the pressure solve (the same numbers)
                // (beside the solve, the pass runs as one loop on a thread of the world's team;
                // in turn with it, in parallel)
                self.fluid
                    .step_beside(w, dt, |w, beside| w.contact_phase(!beside))?;
                mon.finish(w);
            } else {
                self.fluid.step(w, dt)?;
                mon.step(w);
            }
            let clock = std::time::Instant::now();
            let t = self.time(w);
            for (k, r) in mon.records.iter().enumerate().skip(self.seen) {
                let rel = Vec2::new(r.x, r.y) - self.centre;
                if self.trace.at_hole(rel) {
                    self.near_hole_cracks += 1;
                }
                self.extent = self.extent.max(rel.norm());
                self.trace.add(k as u32, rel);
                let win = ((r.time - self.t0) / self.cfg.ae_window) as usize;
                if self.ae.len() <= win {
                    self.ae.resize(win + 1, 0);
                }
                self.ae[win] += 1;
            }
            self.seen = mon.records.len();
            let p = self.fluid.hole_pressure();
            if p > self.peak_pressure {
                self.peak_pressure = p;
                self.peak_time = t;
                self.peak_steps = w.steps;
            }
            if !self.breakdown
                && breakdown_turns(
                    self.cfg.breakdown_drop,
                    self.cfg.breakdown_hold,
                    self.peak_pressure,
                    p,
                    self.near_hole_cracks > 0,
                    w.time,
                    &mut self.below_since,
                )
            {
                self.breakdown = true;
                self.breakdown_pressure = Some(self.peak_pressure);
                self.breakdown_time = Some(self.peak_time);
                self.detected_at = w.time;
                self.injected_at_flag = self.fluid.injected;
            }
            if t >= self.next_record {
                let pt = self.point(w, mon);
                self.series.push(pt);
                self.next_record += self.cfg.record_interval;
            }
            let reason = if self.breakdown && self.past_breakdown_done(w) {
                Some(EndReason::AfterBreakdown)
            } else if self.end_rule_extent() >= self.cfg.extent_fraction * self.half_width {
                Some(EndReason::Extent)
            } else if t >= self.cfg.t_max {
                Some(EndReason::TMax)
            } else {
                None
            };
            if let Some(r) = reason {
                self.end_reason = Some(r);
                self.finished = true;
                self.push_final_point(w, mon);
            }
            w.times.monitors += clock.elapsed().as_secs_f64();
        }
        Ok(self.finished)
    }

    /// The fracture's trend: the principal axis of the second moments of the crack positions
    /// about the hole centre, degrees from x in [0, 180). None without cracks.
    pub fn orientation_deg(records: &[CrackRecord], centre: Vec2) -> Option<f64> {
        principal_axis_deg(records.iter().map(|r| Vec2::new(r.x, r.y) - centre))
    }
}

/// The principal axis of the second moments of points about the origin, degrees from x in
/// [0, 180). None without points.
pub fn principal_axis_deg(points: impl Iterator<Item = Vec2>) -> Option<f64> {
    let (mut sxx, mut syy, mut sxy, mut n) = (0.0, 0.0, 0.0, 0usize);
    for d in points {
        sxx += d.x * d.x;
        syy += d.y * d.y;
        sxy += d.x * d.y;
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let mut a = 0.5 * libm::atan2(2.0 * sxy, sxx - syy).to_degrees();
    if a < 0.0 {
        a += 180.0;
    }
    if a >= 180.0 {
        a -= 180.0;
    }
    Some(a)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The end without breakdown is told apart by the pressure's last quarter and where it
    /// stands against the steady Darcy pressure: still rising; a fall without cracks far
    /// below it (start-up); a plateau or fall far below it, with cracks or without (a yield
    /// through opened paths: the paper configuration's Sh = 0, seed 1 levels off at 2.25 MPa
    /// with 5 cracks, where the undisturbed sediment would hold 216 MPa); near or above it
    /// (leak-off: the 4 mm sample at k0 = 1e-13 levels off at 12.3 kPa against 10.9 kPa).
    #[test]
    fn an_end_without_breakdown_is_classified_by_the_pressure_and_the_darcy_estimate() {
        use NoBreakdown::*;
        let mpa = 1e6;
        // rising by more than 5 % of the final value, wherever it stands
        assert_eq!(
            no_breakdown_kind(0.2 * mpa, 2.0 * mpa, Some(216.0 * mpa), 5),
            Rising
        );
        assert_eq!(no_breakdown_kind(0.2 * mpa, 2.0 * mpa, None, 0), Rising);
        // the paper configuration's Sh = 0, seed 1 (+0.2 % over the last quarter)
        assert_eq!(
            no_breakdown_kind(0.0045 * mpa, 2.25 * mpa, Some(216.5 * mpa), 5),
            Yield
        );
        assert_eq!(
            no_breakdown_kind(-0.3 * mpa, 2.25 * mpa, Some(216.5 * mpa), 5),
            Yield
        );
        // no cracks: a plateau far below is a yield through opened contacts, a fall start-up
        assert_eq!(
            no_breakdown_kind(0.0, 2.25 * mpa, Some(216.5 * mpa), 0),
            Yield
        );
        assert_eq!(
            no_breakdown_kind(-0.3 * mpa, 2.25 * mpa, Some(216.5 * mpa), 0),
            StartUp
        );
        // the 4 mm sample at k0 = 1e-13: levelled off above the estimate
        assert_eq!(no_breakdown_kind(10.0, 12.33e3, Some(10.9e3), 0), LeakOff);
        assert_eq!(no_breakdown_kind(-2e3, 12.33e3, Some(10.9e3), 3), LeakOff);
        // just under half the estimate is far below; just over is not
        assert_eq!(no_breakdown_kind(0.0, 0.49 * mpa, Some(mpa), 1), Yield);
        assert_eq!(no_breakdown_kind(0.0, 0.51 * mpa, Some(mpa), 1), LeakOff);
        // no-flow walls give no estimate: a plateau or a fall is leak-off into the pores
        assert_eq!(no_breakdown_kind(0.0, 2.0 * mpa, None, 5), LeakOff);
    }

    /// A pressure that dips below the threshold for less than the hold time and comes back
    /// does not turn the flag; the running maximum goes on, and a drop that lasts does. With
    /// no hold, the dip turns it (the rule of SPEC section 3).
    #[test]
    fn breakdown_hold_ignores_a_dip_that_recovers() {
        // 1 MPa/s rise to 3 MPa at 3 ms, a 20 % dip for 1 ms, a rise to 4 MPa at 6 ms, then
        // a 30 % fall that lasts
        let p = |t: f64| -> f64 {
            if t < 3e-3 {
                t * 1e9
            } else if t < 4e-3 {
                2.4e6
            } else if t < 6e-3 {
                3e6 + (t - 4e-3) * 5e8
            } else {
                2.8e6
            }
        };
        let run = |hold: f64| {
            let (mut peak, mut peak_t, mut below) = (0.0f64, 0.0, None);
            for k in 0..10_000 {
                let t = k as f64 * 1e-6;
                let q = p(t);
                if q > peak {
                    peak = q;
                    peak_t = t;
                }
                if breakdown_turns(0.15, hold, peak, q, t > 1e-3, t, &mut below) {
                    return Some((peak, peak_t, t));
                }
            }
            None
        };
        let (pb, tb, at) = run(0.0).unwrap();
        assert!((pb - 3e6).abs() < 2e3 && (tb - 3e-3).abs() < 2e-6 && (at - 3e-3).abs() < 2e-6);
        let (pb, tb, at) = run(2e-3).unwrap();
        assert!((pb - 4e6).abs() < 1e3, "{pb}");
        assert!((tb - 6e-3).abs() < 2e-6, "{tb}");
        assert!((at - 8e-3).abs() < 2e-6, "{at}");
        // no crack at the hole: no flag, however far the pressure falls
        let mut below = None;
        assert!(!breakdown_turns(
            0.15, 0.0, 4e6, 1e6, false, 0.0, &mut below
        ));
        assert!(below.is_none());
    }

    /// The fracture grown from the hole: a lone crack far out does not extend it; a chain
    /// of cracks from the hole does, whatever the order they form in, and a crack waiting
    /// apart joins when the chain reaches it; a gap wider than the link stays apart.
    #[test]
    fn the_fracture_from_the_hole_follows_linked_cracks_only() {
        let v = |x: f64, y: f64| Vec2::new(x * 1e-3, y * 1e-3);
        let far = v(0.1, 3.4).norm();
        // near: 0.7 mm from the centre, link 0.5 mm
        let mut t = FractureTrace::new(0.7e-3, 0.5e-3);
        t.add(0, v(0.1, 3.4)); // alone near the wall
        assert_eq!((t.extent, t.counts()), (0.0, (0, 1)));
        t.add(1, v(0.1, 0.6)); // at the hole
        assert_eq!(t.counts(), (1, 1));
        // the chain up to the lone crack, 0.4 mm apart, its far end first: each waits
        // until a crack links it to the hole
        for (k, y) in [2.2, 1.8, 3.0, 2.6, 1.0].into_iter().enumerate() {
            t.add(2 + k as u32, v(0.1, y));
        }
        assert_eq!(t.counts(), (2, 5));
        t.add(7, v(0.1, 1.4));
        assert_eq!(t.counts(), (8, 0));
        assert_eq!(t.extent, far);
        // 0.6 mm beyond the end of the chain: apart, and the extent stays
        t.add(8, v(0.1, 4.0));
        assert_eq!(t.counts(), (8, 1));
        assert_eq!(t.extent, far);
        // the order does not change the fracture
        let mut u = FractureTrace::new(0.7e-3, 0.5e-3);
        for (k, y) in [4.0, 1.0, 2.6, 3.0, 1.4, 1.8, 2.2, 0.6, 3.4]
            .into_iter()
            .enumerate()
        {
            u.add(k as u32, v(0.1, y));
        }
        assert_eq!(u.counts(), t.counts());
        assert_eq!(u.extent, t.extent);
    }

    #[test]
    fn end_reason_names_are_the_serde_names() {
        for r in [
            EndReason::AfterBreakdown,
            EndReason::Extent,
            EndReason::TMax,
        ] {
            assert_eq!(serde_json::to_value(r).unwrap(), r.name());
        }
    }

    fn rec(x: f64, y: f64) -> CrackRecord {
        CrackRecord {
            time: 0.0,
            x,
            y,
            length: 1e-4,
            orientation_deg: 0.0,
            mode: crate::model::CrackMode::Tensile,
            contact_type: crate::model::ContactType::SS,
            energy: 0.0,
        }
    }

    #[test]
    fn orientation_is_the_principal_axis() {
        let c = Vec2::new(1.0, 1.0);
        let along_y: Vec<_> = (-5..=5)
            .map(|k| rec(1.0 + 0.01 * (k % 2) as f64, 1.0 + 0.1 * k as f64))
            .collect();
        let a = Hf::orientation_deg(&along_y, c).unwrap();
        assert!((a - 90.0).abs() < 2.0, "{a}");
        let diag: Vec<_> = (-5..=5)
            .map(|k| rec(1.0 + 0.1 * k as f64, 1.0 + 0.1 * k as f64))
            .collect();
        let a = Hf::orientation_deg(&diag, c).unwrap();
        assert!((a - 45.0).abs() < 1e-9, "{a}");
        assert!(Hf::orientation_deg(&[], c).is_none());
    }

    #[test]
    fn rate_inputs_interpolate() {
        let pts = [(0.0, 0.0), (1e-3, 2e-6), (2e-3, 2e-6)];
        assert_eq!(interpolate(&pts, -1.0), 0.0);
        assert!((interpolate(&pts, 0.5e-3) - 1e-6).abs() < 1e-18);
        assert_eq!(interpolate(&pts, 1.5e-3), 2e-6);
        assert_eq!(interpolate(&pts, 5.0), 2e-6);
        let lin = RateInput::Linear {
            t_ref: 1e-3,
            rate: 1e-6,
            slope: 1e-3,
        };
        assert!((lin.at(2e-3, 0.0) - 2e-6).abs() < 1e-18);
        assert_eq!(lin.at(-1.0, 0.0), 0.0);
        assert_eq!(RateInput::Constant.at(3.0, 4e-7), 4e-7);
    }
}
