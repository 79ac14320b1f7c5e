//! One instance of the well unit: the FMI 2.0 state machine, the variable table and the FMU
//! states. The C functions in `ffi.rs` only check pointers and call into this.

use crate::well::{WellParams, WellState};
use std::collections::HashMap;

/// This FMU's GUID (modelDescription.xml must carry the same; a test checks it).
pub const GUID: &str = "{5c0f3f38-6a0e-4d49-9a43-2b8f0d7c6e11}";

pub use hbsfrac_fmi2::{LogFn, Status};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    Initialization,
    StepComplete,
    Terminated,
    Error,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    Input,
    Output,
    Parameter,
    Calculated,
}

/// The variables: value reference, name, causality, and for inputs and parameters the range.
pub struct VarInfo {
    pub vr: u32,
    pub name: &'static str,
    pub causality: Causality,
    pub min: f64,
    pub max: f64,
}

const fn var(vr: u32, name: &'static str, causality: Causality, min: f64, max: f64) -> VarInfo {
    VarInfo {
        vr,
        name,
        causality,
        min,
        max,
    }
}

use Causality::*;
const INF: f64 = f64::INFINITY;

/// The table modelDescription.xml declares (the test `xml_matches_the_table` compares them).
pub const VARS: &[VarInfo] = &[
    var(1, "pump_rate", Input, -1.0, 1.0),
    var(2, "bottomhole_pressure", Input, -1e6, 1e9),
    var(10, "surface_pressure", Output, -INF, INF),
    var(11, "formation_rate", Output, -INF, INF),
    var(12, "formation_rate_per_metre", Output, -INF, INF),
    var(13, "friction_loss", Output, -INF, INF),
    var(14, "hydrostatic_head", Calculated, -INF, INF),
    var(15, "pumped_volume", Output, -INF, INF),
    var(16, "delivered_volume", Output, -INF, INF),
    var(17, "stored_volume", Output, -INF, INF),
    var(18, "wellbore_storage", Calculated, -INF, INF),
    var(19, "laminar_resistance", Calculated, -INF, INF),
    var(100, "well_length", Parameter, 1e-3, 2e4),
    var(101, "true_vertical_depth", Parameter, 0.0, 2e4),
    var(102, "inner_diameter", Parameter, 1e-5, 2.0),
    var(103, "roughness", Parameter, 0.0, 0.1),
    var(104, "fluid_density", Parameter, 1.0, 1e4),
    var(105, "fluid_viscosity", Parameter, 1e-6, 1e3),
    var(106, "fluid_bulk_modulus", Parameter, 1e5, 1e11),
    var(107, "formation_thickness", Parameter, 1e-4, 1e3),
];

pub fn lookup(vr: u32) -> Option<&'static VarInfo> {
    VARS.iter().find(|v| v.vr == vr)
}

pub const LOG_CATEGORIES: &[&str] = &[
    "logStatusError",
    "logStatusWarning",
    "logStatusDiscard",
    "logCalls",
];

/// Everything an FMU state holds: the whole instance but its name and logger.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Saved {
    pub phase: Phase,
    pub params: WellParams,
    pub pump_rate: f64,
    pub bottomhole_pressure: f64,
    pub state: WellState,
}

pub struct Instance {
    name: String,
    log: LogFn,
    logging_on: bool,
    categories: Vec<String>,
    cur: Saved,
    start_time: f64,
    /// Live FMU states, keyed by the address handed out (so a foreign pointer is refused).
    states: HashMap<usize, Box<Saved>>,
}

const MAGIC: &[u8; 8] = b"HBSWELL\x01";
const FIELDS: usize = 16;
pub const SERIALIZED_LEN: usize = MAGIC.len() + 38 + 1 + 8 * FIELDS;

impl Instance {
    pub fn new(name: &str, log: LogFn, logging_on: bool) -> Self {
        let params = WellParams::default();
        Instance {
            name: name.to_string(),
            log,
            logging_on,
            categories: LOG_CATEGORIES.iter().map(|s| s.to_string()).collect(),
            cur: Saved {
                phase: Phase::Instantiated,
                params,
                pump_rate: 0.0,
                bottomhole_pressure: 0.0,
                state: WellState::at_rest(&params, 0.0, 0.0),
            },
            start_time: 0.0,
            states: HashMap::new(),
        }
    }

    pub fn phase(&self) -> Phase {
        self.cur.phase
    }

    fn emit(&self, status: Status, category: &str, msg: &str) {
        // errors and warnings are always reported; the rest only when asked for
        let wanted = matches!(
            status,
            Status::Error | Status::Warning | Status::Discard | Status::Fatal
        ) || (self.logging_on && self.categories.iter().any(|c| c == category));
        if wanted {
            (self.log)(status, category, &format!("{}: {msg}", self.name));
        }
    }

    /// Log that a status cannot be given and return fmi2Discard (FMI 2.0, section 4.2.3).
    pub fn unavailable(&self, func: &str, msg: impl AsRef<str>) -> Status {
        self.emit(
            Status::Discard,
            "logStatusDiscard",
            &format!("{func}: {}", msg.as_ref()),
        );
        Status::Discard
    }

    /// Log an error and return fmi2Error (the instance stays usable: a refused call changes
    /// nothing).
    pub fn error(&self, func: &str, msg: impl AsRef<str>) -> Status {
        self.emit(
            Status::Error,
            "logStatusError",
            &format!("{func}: {}", msg.as_ref()),
        );
        Status::Error
    }

    /// A failure that leaves the instance unusable (a caught panic).
    pub fn fail(&mut self, func: &str, msg: &str) {
        self.cur.phase = Phase::Error;
        self.emit(
            Status::Error,
            "logStatusError",
            &format!("{func}: internal error: {msg}"),
        );
    }

    fn calls(&self, msg: String) {
        if self.logging_on {
            self.emit(Status::Ok, "logCalls", &msg);
        }
    }

    fn require(&self, func: &str, allowed: &[Phase]) -> Result<(), Status> {
        if allowed.contains(&self.cur.phase) {
            Ok(())
        } else {
            Err(self.error(
                func,
                format!("not allowed in the {:?} state", self.cur.phase),
            ))
        }
    }

    pub fn set_debug_logging(&mut self, on: bool, cats: &[String]) -> Status {
        for c in cats {
            if !LOG_CATEGORIES.contains(&c.as_str()) {
                return self.error(
                    "fmi2SetDebugLogging",
                    format!("unknown log category {c:?} (known: {LOG_CATEGORIES:?})"),
                );
            }
        }
        self.logging_on = on;
        self.categories = if cats.is_empty() {
            LOG_CATEGORIES.iter().map(|s| s.to_string()).collect()
        } else {
            cats.to_vec()
        };
        Status::Ok
    }

    pub fn setup_experiment(&mut self, start: f64) -> Status {
        const F: &str = "fmi2SetupExperiment";
        if let Err(s) = self.require(F, &[Phase::Instantiated]) {
            return s;
        }
        if !start.is_finite() {
            return self.error(F, format!("startTime = {start} is not finite"));
        }
        self.start_time = start;
        Status::Ok
    }

    pub fn enter_initialization_mode(&mut self) -> Status {
        if let Err(s) = self.require("fmi2EnterInitializationMode", &[Phase::Instantiated]) {
            return s;
        }
        self.cur.phase = Phase::Initialization;
        self.cur.state = WellState::at_rest(
            &self.cur.params,
            self.cur.bottomhole_pressure,
            self.start_time,
        );
        Status::Ok
    }

    pub fn exit_initialization_mode(&mut self) -> Status {
        const F: &str = "fmi2ExitInitializationMode";
        if let Err(s) = self.require(F, &[Phase::Initialization]) {
            return s;
        }
        if let Err(e) = self.cur.params.validate() {
            return self.error(F, e.0);
        }
        self.cur.state = WellState::at_rest(
            &self.cur.params,
            self.cur.bottomhole_pressure,
            self.start_time,
        );
        self.cur.phase = Phase::StepComplete;
        self.calls(format!(
            "{F}: storage {:e} m3/Pa, laminar resistance {:e} Pa s/m3, head {} Pa",
            self.cur.params.storage(),
            self.cur.params.laminar_resistance(),
            self.cur.params.head()
        ));
        Status::Ok
    }

    pub fn terminate(&mut self) -> Status {
        if let Err(s) = self.require("fmi2Terminate", &[Phase::StepComplete]) {
            return s;
        }
        self.cur.phase = Phase::Terminated;
        Status::Ok
    }

    pub fn reset(&mut self) -> Status {
        let params = WellParams::default();
        self.cur = Saved {
            phase: Phase::Instantiated,
            params,
            pump_rate: 0.0,
            bottomhole_pressure: 0.0,
            state: WellState::at_rest(&params, 0.0, 0.0),
        };
        self.start_time = 0.0;
        Status::Ok
    }

    fn value(&self, vr: u32) -> f64 {
        let p = &self.cur.params;
        let s = &self.cur.state;
        let q = || s.formation_rate(p, self.cur.bottomhole_pressure);
        match vr {
            1 => self.cur.pump_rate,
            2 => self.cur.bottomhole_pressure,
            10 => s.surface_pressure(p),
            11 => q(),
            12 => q() / p.formation_thickness,
            13 => p.friction(q()),
            14 => p.head(),
            15 => s.pumped,
            16 => s.delivered,
            17 => s.stored,
            18 => p.storage(),
            19 => p.laminar_resistance(),
            100 => p.length,
            101 => p.true_vertical_depth,
            102 => p.diameter,
            103 => p.roughness,
            104 => p.density,
            105 => p.viscosity,
            106 => p.bulk_modulus,
            107 => p.formation_thickness,
            _ => f64::NAN,
        }
    }

    pub fn get_real(&self, func: &str, vrs: &[u32], out: &mut [f64]) -> Status {
        if let Err(s) = self.require(
            func,
            &[
                Phase::Initialization,
                Phase::StepComplete,
                Phase::Terminated,
                Phase::Error,
            ],
        ) {
            return s;
        }
        for &vr in vrs {
            if lookup(vr).is_none() {
                return self.error(func, format!("unknown Real value reference {vr}"));
            }
        }
        for (o, &vr) in out.iter_mut().zip(vrs) {
            *o = self.value(vr);
        }
        Status::Ok
    }

    /// Set Reals: all checked first, then all applied (a refused call changes nothing).
    pub fn set_real(&mut self, func: &str, vrs: &[u32], xs: &[f64]) -> Status {
        let mut next = self.cur;
        for (&vr, &x) in vrs.iter().zip(xs) {
            let Some(v) = lookup(vr) else {
                return self.error(func, format!("unknown Real value reference {vr}"));
            };
            let allowed: &[Phase] = match v.causality {
                Input => &[
                    Phase::Instantiated,
                    Phase::Initialization,
                    Phase::StepComplete,
                ],
                Parameter => &[Phase::Instantiated, Phase::Initialization],
                Output | Calculated => {
                    return self.error(
                        func,
                        format!("{} (vr {vr}) is an output and cannot be set", v.name),
                    )
                }
            };
            if !allowed.contains(&self.cur.phase) {
                return self.error(
                    func,
                    format!(
                        "{} (vr {vr}) cannot be set in the {:?} state",
                        v.name, self.cur.phase
                    ),
                );
            }
            if !(x.is_finite() && x >= v.min && x <= v.max) {
                return self.error(
                    func,
                    format!(
                        "{} = {x} is outside its allowed range [{:e}, {:e}]",
                        v.name, v.min, v.max
                    ),
                );
            }
            let p = &mut next.params;
            match vr {
                1 => next.pump_rate = x,
                2 => next.bottomhole_pressure = x,
                100 => p.length = x,
                101 => p.true_vertical_depth = x,
                102 => p.diameter = x,
                103 => p.roughness = x,
                104 => p.density = x,
                105 => p.viscosity = x,
                106 => p.bulk_modulus = x,
                107 => p.formation_thickness = x,
                _ => unreachable!("every settable variable is matched"),
            }
        }
        if self.cur.phase == Phase::Initialization {
            // the initial state follows the start values until the end of initialisation
            next.state =
                WellState::at_rest(&next.params, next.bottomhole_pressure, self.start_time);
        }
        self.cur = next;
        Status::Ok
    }

    /// Integer, Boolean and String access: this FMU has no such variables.
    pub fn no_such_kind(&self, func: &str, vrs: &[u32]) -> Status {
        match vrs.first() {
            None => Status::Ok,
            Some(vr) => self.error(
                func,
                format!("unknown value reference {vr} (all variables are Real)"),
            ),
        }
    }

    pub fn do_step(&mut self, t: f64, h: f64) -> Status {
        const F: &str = "fmi2DoStep";
        if let Err(s) = self.require(F, &[Phase::StepComplete]) {
            return s;
        }
        let now = self.cur.state.time;
        if !(h.is_finite() && h > 0.0) {
            return self.error(
                F,
                format!("communicationStepSize = {h} must be positive and finite"),
            );
        }
        if !t.is_finite() || (t - now).abs() > 1e-9 * (1.0 + now.abs()) {
            return self.error(
                F,
                format!("currentCommunicationPoint = {t} is not the unit's time {now}"),
            );
        }
        let mut next = self.cur.state;
        next.time = t;
        match next.advance(
            &self.cur.params,
            self.cur.pump_rate,
            self.cur.bottomhole_pressure,
            h,
        ) {
            Ok(n) => {
                self.cur.state = next;
                self.calls(format!("{F}: t = {t}, h = {h}: {n} sub-steps"));
                Status::Ok
            }
            Err(e) => self.error(F, e),
        }
    }

    pub fn last_time(&self) -> f64 {
        self.cur.state.time
    }

    // ------------------------------------------------------------ FMU states

    pub fn get_state(&mut self, func: &str, existing: Option<usize>) -> Result<usize, Status> {
        if let Some(k) = existing {
            match self.states.get_mut(&k) {
                Some(b) => {
                    **b = self.cur;
                    return Ok(k);
                }
                None => {
                    return Err(self.error(func, "the FMUstate is not one of this instance's"));
                }
            }
        }
        let b = Box::new(self.cur);
        let k = &*b as *const Saved as usize;
        self.states.insert(k, b);
        Ok(k)
    }

    pub fn set_state(&mut self, func: &str, k: usize) -> Status {
        match self.states.get(&k) {
            Some(b) => {
                self.cur = **b;
                Status::Ok
            }
            None => self.error(func, "the FMUstate is not one of this instance's"),
        }
    }

    pub fn free_state(&mut self, func: &str, k: usize) -> Status {
        match self.states.remove(&k) {
            Some(_) => Status::Ok,
            None => self.error(func, "the FMUstate is not one of this instance's"),
        }
    }

    pub fn serialize(&self, func: &str, k: usize) -> Result<Vec<u8>, Status> {
        let Some(s) = self.states.get(&k) else {
            return Err(self.error(func, "the FMUstate is not one of this instance's"));
        };
        Ok(encode(s))
    }

    pub fn deserialize(
        &mut self,
        func: &str,
        bytes: &[u8],
        existing: Option<usize>,
    ) -> Result<usize, Status> {
        let s = decode(bytes).map_err(|e| self.error(func, e))?;
        if let Some(k) = existing {
            if let Some(b) = self.states.get_mut(&k) {
                **b = s;
                return Ok(k);
            }
            return Err(self.error(func, "the FMUstate is not one of this instance's"));
        }
        let b = Box::new(s);
        let k = &*b as *const Saved as usize;
        self.states.insert(k, b);
        Ok(k)
    }
}

fn phase_code(p: Phase) -> u8 {
    match p {
        Phase::Instantiated => 0,
        Phase::Initialization => 1,
        Phase::StepComplete => 2,
        Phase::Terminated => 3,
        Phase::Error => 4,
    }
}

fn fields(s: &Saved) -> [f64; FIELDS] {
    let p = &s.params;
    let w = &s.state;
    [
        p.length,
        p.true_vertical_depth,
        p.diameter,
        p.roughness,
        p.density,
        p.viscosity,
        p.bulk_modulus,
        p.formation_thickness,
        s.pump_rate,
        s.bottomhole_pressure,
        w.time,
        w.stored,
        w.p_s0,
        w.pumped,
        w.delivered,
        0.0, // reserved
    ]
}

/// The serialized form: magic, GUID, phase, then the fields as little-endian f64.
pub fn encode(s: &Saved) -> Vec<u8> {
    let mut b = Vec::with_capacity(SERIALIZED_LEN);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(GUID.as_bytes());
    b.push(phase_code(s.phase));
    for x in fields(s) {
        b.extend_from_slice(&x.to_le_bytes());
    }
    b
}

pub fn decode(b: &[u8]) -> Result<Saved, String> {
    if b.len() != SERIALIZED_LEN || &b[..8] != MAGIC {
        return Err(format!(
            "not a serialized state of this well unit ({} bytes; expected {SERIALIZED_LEN} starting with its magic)",
            b.len()
        ));
    }
    if &b[8..46] != GUID.as_bytes() {
        return Err(
            "the serialized state is from another version of the well unit (GUID differs)".into(),
        );
    }
    let phase = match b[46] {
        0 => Phase::Instantiated,
        1 => Phase::Initialization,
        2 => Phase::StepComplete,
        3 => Phase::Terminated,
        // a state taken after an internal failure reads back as it was written
        4 => Phase::Error,
        x => return Err(format!("the serialized state has an invalid phase {x}")),
    };
    let mut f = [0.0; FIELDS];
    for (k, x) in f.iter_mut().enumerate() {
        let o = 47 + 8 * k;
        *x = f64::from_le_bytes(b[o..o + 8].try_into().expect("8 bytes"));
    }
    let params = WellParams {
        length: f[0],
        true_vertical_depth: f[1],
        diameter: f[2],
        roughness: f[3],
        density: f[4],
        viscosity: f[5],
        bulk_modulus: f[6],
        formation_thickness: f[7],
    };
    params
        .validate()
        .map_err(|e| format!("the serialized state holds an invalid parameter: {e}"))?;
    if f[8..15].iter().any(|x| !x.is_finite()) {
        return Err("the serialized state holds a non-finite value".into());
    }
    Ok(Saved {
        phase,
        params,
        pump_rate: f[8],
        bottomhole_pressure: f[9],
        state: WellState {
            time: f[10],
            stored: f[11],
            p_s0: f[12],
            pumped: f[13],
            delivered: f[14],
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> Instance {
        Instance::new("t", Box::new(|_, _, _| {}), false)
    }

    #[test]
    fn xml_matches_the_table() {
        let xml = include_str!("../modelDescription.xml");
        assert!(xml.contains(&format!("guid=\"{GUID}\"")));
        let mut n = 0;
        for line in xml.lines() {
            if let Some(i) = line.find("<ScalarVariable name=\"") {
                let rest = &line[i + 22..];
                let name = &rest[..rest.find('"').unwrap()];
                let vr: u32 = {
                    let j = line.find("valueReference=\"").unwrap() + 16;
                    line[j..j + line[j..].find('"').unwrap()].parse().unwrap()
                };
                let v = lookup(vr).unwrap_or_else(|| panic!("vr {vr} not in the table"));
                assert_eq!(v.name, name);
                n += 1;
            }
        }
        assert_eq!(n, VARS.len());
    }

    #[test]
    fn states_round_trip_through_bytes() {
        let mut i = quiet();
        i.enter_initialization_mode();
        i.set_real("s", &[1, 2], &[1e-6, 5e5]);
        i.exit_initialization_mode();
        assert_eq!(i.do_step(0.0, 1e-4), Status::Ok);
        let k = i.get_state("g", None).unwrap();
        let bytes = i.serialize("s", k).unwrap();
        assert_eq!(bytes.len(), SERIALIZED_LEN);
        let back = decode(&bytes).unwrap();
        assert_eq!(back, i.cur);
        let mut bad = bytes.clone();
        bad[10] ^= 1;
        assert!(decode(&bad).is_err());
        assert!(decode(&bytes[..40]).is_err());
        // every phase a state can be taken in reads back, the Error phase too
        i.fail("test", "a failure");
        let k = i.get_state("g", None).unwrap();
        let back = decode(&i.serialize("s", k).unwrap()).unwrap();
        assert_eq!(back.phase, Phase::Error);
        assert_eq!(back, i.cur);
    }

    #[test]
    fn a_refused_set_changes_nothing() {
        let mut i = quiet();
        let before = i.cur;
        assert_eq!(i.set_real("s", &[100, 102], &[10.0, -1.0]), Status::Error);
        assert_eq!(i.cur, before);
        assert_eq!(i.set_real("s", &[10], &[1.0]), Status::Error);
        assert_eq!(i.set_real("s", &[7], &[1.0]), Status::Error);
    }
}
