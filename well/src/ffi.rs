//! The 34 exported FMI 2.0 functions of the well unit, from the export layer shared with the
//! DEM unit (`hbsfrac_fmi2`): [`Instance`] as its `Slave`.

use crate::instance::{Instance, Status, GUID};
use hbsfrac_fmi2::{Access, LogFn, Slave, StateHandle};
use std::path::PathBuf;

impl Slave for Instance {
    const GUID: &'static str = GUID;
    const MAGIC: u64 = 0x6862_7377_656c_6c31;

    fn new(name: &str, _resources: Option<PathBuf>, log: LogFn, logging_on: bool) -> Self {
        Instance::new(name, log, logging_on)
    }
    fn error(&self, func: &str, msg: String) -> Status {
        Instance::error(self, func, msg)
    }
    fn unavailable(&self, func: &str, msg: String) -> Status {
        Instance::unavailable(self, func, msg)
    }
    fn warn(&self, _func: &str, _msg: String) {
        // the well reads no resources: an unusable resource location does not matter
    }
    fn fail(&mut self, func: &str, msg: &str) {
        Instance::fail(self, func, msg)
    }
    fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status {
        Instance::set_debug_logging(self, on, categories)
    }
    fn setup_experiment(
        &mut self,
        _tolerance: Option<f64>,
        start: f64,
        _stop: Option<f64>,
    ) -> Status {
        Instance::setup_experiment(self, start)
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
        match access {
            Access::Real => self.get_real(func, vrs, out),
            _ => self.no_such_kind(func, vrs),
        }
    }
    fn set(&mut self, func: &str, access: Access, vrs: &[u32], xs: &[f64]) -> Status {
        match access {
            Access::Real => self.set_real(func, vrs, xs),
            _ => self.no_such_kind(func, vrs),
        }
    }
    fn get_state(&mut self, existing: Option<StateHandle>) -> Result<StateHandle, Status> {
        Instance::get_state(self, "fmi2GetFMUstate", existing.map(|p| p as usize))
            .map(|k| k as StateHandle)
    }
    fn set_state(&mut self, s: StateHandle) -> Status {
        Instance::set_state(self, "fmi2SetFMUstate", s as usize)
    }
    fn free_state(&mut self, s: StateHandle) -> Status {
        Instance::free_state(self, "fmi2FreeFMUstate", s as usize)
    }
    fn serialize_state(&self, s: StateHandle) -> Result<Vec<u8>, Status> {
        self.serialize("fmi2SerializeFMUstate", s as usize)
    }
    fn deserialize_state(
        &mut self,
        bytes: &[u8],
        existing: Option<StateHandle>,
    ) -> Result<StateHandle, Status> {
        self.deserialize(
            "fmi2DeSerializeFMUstate",
            bytes,
            existing.map(|p| p as usize),
        )
        .map(|k| k as StateHandle)
    }
    fn set_input_derivatives(&mut self, _vrs: &[u32], orders: &[i32], _xs: &[f64]) -> Status {
        if orders.is_empty() {
            return Status::Ok;
        }
        Instance::error(
            self,
            "fmi2SetRealInputDerivatives",
            "inputs are held constant over a step (canInterpolateInputs = false)",
        )
    }
    fn do_step(&mut self, t: f64, h: f64) -> Status {
        Instance::do_step(self, t, h)
    }
    fn last_successful_time(&self, _func: &str) -> Result<f64, Status> {
        Ok(self.last_time())
    }
    fn terminated(&self, _func: &str) -> Result<bool, Status> {
        // the well never ends a simulation by itself
        Ok(false)
    }
}

hbsfrac_fmi2::export_fmi2!(Instance);
