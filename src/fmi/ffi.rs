//! The exported FMI 2.0 functions (all 34 of the common and Co-Simulation interface), from
//! the export layer shared with the well unit (`hbsfrac_fmi2`): [`Instance`] as its
//! `Slave`. The layer checks the pointers (a null pointer is named in the logged message),
//! turns the C arguments into slices and runs these methods inside `catch_unwind`, so no
//! panic crosses the C boundary: a panic is logged and leaves the instance in the Error state.

use super::instance::{FmuState, Instance, Status};
use super::model::{self, Kind};
use hbsfrac_fmi2::{Access, LogFn, Slave, StateHandle};
use std::path::PathBuf;

fn kind(a: Access) -> Kind {
    match a {
        Access::Real => Kind::Real,
        Access::Integer => Kind::Integer,
        Access::Boolean => Kind::Boolean,
        Access::String => Kind::String,
    }
}

fn state(h: StateHandle) -> *const FmuState {
    h as *const FmuState
}

impl Slave for Instance {
    const GUID: &'static str = model::GUID;
    const MAGIC: u64 = 0x6862_7366_7261_6331;

    fn new(name: &str, resources: Option<PathBuf>, log: LogFn, logging_on: bool) -> Self {
        Instance::new(name, resources, log, logging_on)
    }
    fn error(&self, func: &str, msg: String) -> Status {
        Instance::error(self, func, msg)
    }
    fn unavailable(&self, func: &str, msg: String) -> Status {
        self.log(
            Status::Discard,
            "logStatusDiscard",
            &format!("{func}: {msg}"),
        );
        Status::Discard
    }
    fn warn(&self, func: &str, msg: String) {
        self.log(
            Status::Warning,
            "logStatusWarning",
            &format!("{func}: {msg}; the shipped sample will not be used"),
        );
    }
    fn fail(&mut self, func: &str, msg: &str) {
        Instance::fail(self, func, msg);
    }
    fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        Instance::set_debug_logging(self, on, categories)
    }
    fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start: f64,
        stop: Option<f64>,
    ) -> Status {
        Instance::setup_experiment(self, tolerance, start, stop)
    }
    fn enter_initialization_mode(&mut self) -> Status {
        Instance::enter_initialization_mode(self)
    }
    fn exit_initialization_mode(&mut self) -> Status {
        Instance::exit_initialization_mode(self)
    }
    fn terminate(&mut self) -> Status {
        Instance::terminate(self)
    }
    fn reset(&mut self) -> Status {
        Instance::reset(self)
    }
    fn get(&self, func: &str, access: Access, vrs: &[u32], out: &mut [f64]) -> Status {
        Instance::get(self, func, kind(access), vrs, out)
    }
    fn set(&mut self, func: &str, access: Access, vrs: &[u32], xs: &[f64]) -> Status {
        Instance::set(self, func, kind(access), vrs, xs)
    }
    fn get_state(&mut self, existing: Option<StateHandle>) -> Result<StateHandle, Status> {
        Instance::get_state(self, existing.map(state)).map(|p| p as StateHandle)
    }
    fn set_state(&mut self, s: StateHandle) -> Status {
        Instance::set_state(self, state(s))
    }
    fn free_state(&mut self, s: StateHandle) -> Status {
        Instance::free_state(self, state(s))
    }
    fn serialize_state(&self, s: StateHandle) -> Result<Vec<u8>, Status> {
        Instance::serialize_state(self, state(s))
    }
    fn serialized_state_size(&self, s: StateHandle) -> Result<usize, Status> {
        Instance::serialized_state_size(self, state(s))
    }
    fn deserialize_state(
        &mut self,
        bytes: &[u8],
        existing: Option<StateHandle>,
    ) -> Result<StateHandle, Status> {
        Instance::deserialize_state(self, bytes, existing.map(state)).map(|p| p as StateHandle)
    }
    fn set_input_derivatives(&mut self, vrs: &[u32], orders: &[i32], xs: &[f64]) -> Status {
        Instance::set_input_derivatives(self, vrs, orders, xs)
    }
    fn do_step(&mut self, t: f64, h: f64) -> Status {
        Instance::do_step(self, t, h)
    }
    fn last_successful_time(&self, func: &str) -> Result<f64, Status> {
        Instance::last_successful_time(self, func)
    }
    fn terminated(&self, func: &str) -> Result<bool, Status> {
        Instance::terminated(self, func)
    }
}

hbsfrac_fmi2::export_fmi2!(Instance);
