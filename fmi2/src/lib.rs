//! The FMI 2.0 Co-Simulation export layer shared by the project's FMUs (the DEM unit
//! `hbsfrac` and the well unit `hbsfrac_well`).
//!
//! An FMU implements [`Slave`] for its instance type (pure Rust: slices, strings, handles
//! as addresses) and invokes [`export_fmi2!`] once in its cdylib, which defines the 34
//! `fmi2*` functions. Each of them checks its pointers (a null pointer is named in the logged
//! message), turns the C arguments into slices and runs the instance method inside
//! `catch_unwind`, so no panic crosses the C boundary: a panic is logged and leaves the
//! instance in its error state ([`Slave::fail`]).

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

pub mod uri;

/// fmi2Status.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    Ok = 0,
    Warning = 1,
    Discard = 2,
    Error = 3,
    Fatal = 4,
}

/// Which getter or setter family a call came through.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    Real,
    Integer,
    Boolean,
    String,
}

/// The logger handed to an instance: (status, category, message).
pub type LogFn = Box<dyn Fn(Status, &str, &str) + Send>;

/// An FMU state handle as the master sees it (the instance keeps the states; the handle is
/// their address, checked against its registry).
pub type StateHandle = *mut c_void;

/// One FMU instance, as the exported functions drive it. Methods that fail log their reason
/// and return (or carry) the status to hand back.
pub trait Slave: Sized {
    /// The GUID of the model description this code implements.
    const GUID: &'static str;
    /// Marks a live component of this type (guards against stale or foreign pointers,
    /// including another FMU's component in the same process).
    const MAGIC: u64;

    fn new(name: &str, resources: Option<PathBuf>, log: LogFn, logging_on: bool) -> Self;
    /// Log `msg` as an error of `func`; returns [`Status::Error`].
    fn error(&self, func: &str, msg: String) -> Status;
    /// Log a warning (a resource location that cannot be used, ...).
    fn warn(&self, func: &str, msg: String);
    /// Log that `func` cannot give the status asked for; returns [`Status::Discard`], what
    /// FMI 2.0 (section 4.2.3) asks of a slave that cannot retrieve a status.
    fn unavailable(&self, func: &str, msg: String) -> Status;
    /// An internal failure (a caught panic): log it and enter the error state.
    fn fail(&mut self, func: &str, msg: &str);
    fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Status;
    fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>)
        -> Status;
    fn enter_initialization_mode(&mut self) -> Status;
    fn exit_initialization_mode(&mut self) -> Status;
    fn terminate(&mut self) -> Status;
    fn reset(&mut self) -> Status;
    /// Values of `vrs` into `out` (Integer and Boolean as f64; String variables have none).
    fn get(&self, func: &str, access: Access, vrs: &[u32], out: &mut [f64]) -> Status;
    /// Set `vrs` to `xs` (all checked before any is applied).
    fn set(&mut self, func: &str, access: Access, vrs: &[u32], xs: &[f64]) -> Status;
    fn get_state(&mut self, existing: Option<StateHandle>) -> Result<StateHandle, Status>;
    fn set_state(&mut self, state: StateHandle) -> Status;
    fn free_state(&mut self, state: StateHandle) -> Status;
    fn serialize_state(&self, state: StateHandle) -> Result<Vec<u8>, Status>;
    /// The length `serialize_state` would return (by default by serialising; an instance
    /// whose states are large counts instead).
    fn serialized_state_size(&self, state: StateHandle) -> Result<usize, Status> {
        self.serialize_state(state).map(|b| b.len())
    }
    fn deserialize_state(
        &mut self,
        bytes: &[u8],
        existing: Option<StateHandle>,
    ) -> Result<StateHandle, Status>;
    fn set_input_derivatives(&mut self, vrs: &[u32], orders: &[i32], xs: &[f64]) -> Status;
    fn do_step(&mut self, t: f64, h: f64) -> Status;
    fn last_successful_time(&self, func: &str) -> Result<f64, Status>;
    fn terminated(&self, func: &str) -> Result<bool, Status>;
}

/// The exported functions' bodies, generic over the instance type; [`export_fmi2!`] wraps
/// them in `#[no_mangle]` functions.
///
/// # Safety
///
/// Each function takes the arguments of the `fmi2*` C function of the same name, and the
/// caller (the master, through the exported function) must pass what FMI 2.0 requires: a
/// component from this library's `fmi2Instantiate` (or null, or a foreign pointer to a live
/// allocation of at least 8 bytes, which is refused by its magic), and arrays of the stated
/// lengths or null. Null pointers are checked and refused with a logged message.
#[allow(clippy::missing_safety_doc)]
pub mod ffi {
    use super::*;

    pub type Component = *mut c_void;
    pub type Env = *mut c_void;
    type Logger =
        Option<unsafe extern "C" fn(Env, *const c_char, c_int, *const c_char, *const c_char, ...)>;

    /// fmi2CallbackFunctions.
    #[repr(C)]
    pub struct CallbackFunctions {
        logger: Logger,
        allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
        free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
        step_finished: Option<unsafe extern "C" fn(Env, c_int)>,
        component_environment: Env,
    }

    const ERR: c_int = Status::Error as c_int;
    const LAST_SUCCESSFUL_TIME: c_int = 2;
    const TERMINATED: c_int = 3;

    /// `repr(C)`: the magic is the first 8 bytes of every unit's component, whatever its
    /// instance type, so that [`instance`] reads only those of a foreign pointer.
    #[repr(C)]
    struct Wrapper<S> {
        magic: u64,
        inst: S,
    }

    fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
        if let Some(s) = p.downcast_ref::<&str>() {
            s.to_string()
        } else if let Some(s) = p.downcast_ref::<String>() {
            s.clone()
        } else {
            "panic".into()
        }
    }

    /// The instance behind `c`, or None for a null or foreign pointer.
    unsafe fn instance<'a, S: Slave>(c: Component) -> Option<&'a mut S> {
        if c.is_null() {
            return None;
        }
        // the magic alone first: a foreign allocation may be shorter than a Wrapper<S>
        if (c as *const u64).read_unaligned() != S::MAGIC {
            return None;
        }
        let w = &mut *(c as *mut Wrapper<S>);
        Some(&mut w.inst)
    }

    /// Run `body` on the instance behind `c`, catching panics.
    fn guard<S: Slave>(c: Component, func: &str, body: impl FnOnce(&mut S) -> Status) -> c_int {
        let Some(inst) = (unsafe { instance::<S>(c) }) else {
            return ERR;
        };
        let ptr: *mut S = inst;
        match catch_unwind(AssertUnwindSafe(|| body(unsafe { &mut *ptr }))) {
            Ok(s) => s as c_int,
            Err(p) => {
                let msg = panic_message(&p);
                let _ = catch_unwind(AssertUnwindSafe(|| unsafe { &mut *ptr }.fail(func, &msg)));
                ERR
            }
        }
    }

    /// A slice from a C array, or an error naming the null argument.
    unsafe fn slice<'a, S: Slave, T>(
        inst: &S,
        func: &str,
        name: &str,
        p: *const T,
        n: usize,
    ) -> Result<&'a [T], Status> {
        if n == 0 {
            return Ok(&[]);
        }
        if p.is_null() {
            return Err(inst.error(func, format!("{name} is a null pointer (n = {n})")));
        }
        Ok(std::slice::from_raw_parts(p, n))
    }

    unsafe fn slice_mut<'a, S: Slave, T>(
        inst: &S,
        func: &str,
        name: &str,
        p: *mut T,
        n: usize,
    ) -> Result<&'a mut [T], Status> {
        if n == 0 {
            return Ok(&mut []);
        }
        if p.is_null() {
            return Err(inst.error(func, format!("{name} is a null pointer (n = {n})")));
        }
        Ok(std::slice::from_raw_parts_mut(p, n))
    }

    unsafe fn cstr(p: *const c_char) -> Option<String> {
        (!p.is_null()).then(|| CStr::from_ptr(p).to_string_lossy().into_owned())
    }

    /// Write a result through an out pointer (the caller has checked it is not null).
    unsafe fn put<T>(out: *mut T, r: Result<T, Status>) -> Status {
        match r {
            Ok(v) => {
                *out = v;
                Status::Ok
            }
            Err(s) => s,
        }
    }

    fn to_c(s: &str) -> CString {
        CString::new(s.replace('\0', " ")).unwrap_or_default()
    }

    fn null<S: Slave>(inst: &S, func: &str, what: &str) -> Status {
        inst.error(func, format!("{what} is a null pointer"))
    }

    pub fn types_platform() -> *const c_char {
        c"default".as_ptr()
    }

    pub fn version() -> *const c_char {
        c"2.0".as_ptr()
    }

    pub unsafe fn set_debug_logging<S: Slave>(
        c: Component,
        on: c_int,
        n: usize,
        categories: *const *const c_char,
    ) -> c_int {
        const F: &str = "fmi2SetDebugLogging";
        guard::<S>(c, F, |inst| {
            let cats = match slice(inst, F, "categories", categories, n) {
                Ok(s) => s,
                Err(s) => return s,
            };
            let mut names = Vec::with_capacity(n);
            for &p in cats {
                match cstr(p) {
                    Some(s) => names.push(s),
                    None => return null(inst, F, "a category"),
                }
            }
            inst.set_debug_logging(on != 0, &names)
        })
    }

    pub unsafe fn instantiate<S: Slave>(
        instance_name: *const c_char,
        fmu_type: c_int,
        guid: *const c_char,
        resource_location: *const c_char,
        functions: *const CallbackFunctions,
        logging_on: c_int,
    ) -> Component {
        catch_unwind(AssertUnwindSafe(|| {
            instantiate_inner::<S>(
                instance_name,
                fmu_type,
                guid,
                resource_location,
                functions,
                logging_on,
            )
        }))
        .unwrap_or(std::ptr::null_mut())
    }

    unsafe fn instantiate_inner<S: Slave>(
        instance_name: *const c_char,
        fmu_type: c_int,
        guid: *const c_char,
        resource_location: *const c_char,
        functions: *const CallbackFunctions,
        logging_on: c_int,
    ) -> Component {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        let name = cstr(instance_name).unwrap_or_default();
        let logger = (*functions).logger;
        let env = (*functions).component_environment as usize;
        let cname = to_c(&name);
        let log: LogFn = Box::new(move |status: Status, category: &str, msg: &str| {
            if let Some(f) = logger {
                let cat = to_c(category);
                // the message is the format string itself, '%' escaped: right for a master
                // that formats it and readable for one that prints it as is
                let m = to_c(&msg.replace('%', "%%"));
                f(
                    env as Env,
                    cname.as_ptr(),
                    status as c_int,
                    cat.as_ptr(),
                    m.as_ptr(),
                );
            }
        });
        let refuse = |msg: String| -> Component {
            log(
                Status::Error,
                "logStatusError",
                &format!("fmi2Instantiate: {msg}"),
            );
            std::ptr::null_mut()
        };
        if name.trim().is_empty() {
            return refuse("instanceName must be a non-empty string".into());
        }
        if fmu_type != 1 {
            return refuse(format!(
                "fmuType = {fmu_type}: this FMU implements Co-Simulation (fmi2CoSimulation = 1) only"
            ));
        }
        match cstr(guid) {
            Some(g) if g == S::GUID => {}
            Some(g) => {
                return refuse(format!(
                    "GUID {g} does not match this FMU's {} (a modelDescription.xml from another build?)",
                    S::GUID
                ))
            }
            None => return refuse("fmuGUID is a null pointer".into()),
        }
        let (resources, warning) = match cstr(resource_location) {
            None => (None, None),
            Some(u) if u.is_empty() => (None, None),
            Some(u) => match uri::file_uri_to_path(&u) {
                Ok(p) => (Some(p), None),
                Err(e) => (None, Some(e)),
            },
        };
        let inst = S::new(&name, resources, log, logging_on != 0);
        if let Some(e) = warning {
            inst.warn("fmi2Instantiate", e);
        }
        Box::into_raw(Box::new(Wrapper {
            magic: S::MAGIC,
            inst,
        })) as Component
    }

    pub unsafe fn free_instance<S: Slave>(c: Component) {
        if instance::<S>(c).is_none() {
            return;
        }
        let _ = catch_unwind(AssertUnwindSafe(|| {
            let mut w = Box::from_raw(c as *mut Wrapper<S>);
            w.magic = 0;
            drop(w);
        }));
    }

    pub unsafe fn setup_experiment<S: Slave>(
        c: Component,
        tolerance_defined: c_int,
        tolerance: f64,
        start_time: f64,
        stop_time_defined: c_int,
        stop_time: f64,
    ) -> c_int {
        guard::<S>(c, "fmi2SetupExperiment", |inst| {
            inst.setup_experiment(
                (tolerance_defined != 0).then_some(tolerance),
                start_time,
                (stop_time_defined != 0).then_some(stop_time),
            )
        })
    }

    pub unsafe fn enter_initialization_mode<S: Slave>(c: Component) -> c_int {
        guard::<S>(c, "fmi2EnterInitializationMode", |i| {
            i.enter_initialization_mode()
        })
    }

    pub unsafe fn exit_initialization_mode<S: Slave>(c: Component) -> c_int {
        guard::<S>(c, "fmi2ExitInitializationMode", |i| {
            i.exit_initialization_mode()
        })
    }

    pub unsafe fn terminate<S: Slave>(c: Component) -> c_int {
        guard::<S>(c, "fmi2Terminate", |i| i.terminate())
    }

    pub unsafe fn reset<S: Slave>(c: Component) -> c_int {
        guard::<S>(c, "fmi2Reset", |i| i.reset())
    }

    /// Getters: values through f64, converted to the C type.
    pub unsafe fn get_values<S: Slave, T: Copy>(
        c: Component,
        func: &str,
        access: Access,
        vr: *const c_uint,
        n: usize,
        value: *mut T,
        conv: impl Fn(f64) -> T,
    ) -> c_int {
        guard::<S>(c, func, |inst| {
            let vrs = match slice(inst, func, "vr", vr, n) {
                Ok(s) => s,
                Err(s) => return s,
            };
            let out = match slice_mut(inst, func, "value", value, n) {
                Ok(s) => s,
                Err(s) => return s,
            };
            let mut tmp = vec![0.0; n];
            let s = inst.get(func, access, vrs, &mut tmp);
            if s == Status::Ok {
                for (o, x) in out.iter_mut().zip(tmp) {
                    *o = conv(x);
                }
            }
            s
        })
    }

    pub unsafe fn set_values<S: Slave, T: Copy>(
        c: Component,
        func: &str,
        access: Access,
        vr: *const c_uint,
        n: usize,
        value: *const T,
        conv: impl Fn(T) -> f64,
    ) -> c_int {
        guard::<S>(c, func, |inst| {
            let vrs = match slice(inst, func, "vr", vr, n) {
                Ok(s) => s,
                Err(s) => return s,
            };
            let xs = match slice(inst, func, "value", value, n) {
                Ok(s) => s,
                Err(s) => return s,
            };
            let xs: Vec<f64> = xs.iter().map(|&x| conv(x)).collect();
            inst.set(func, access, vrs, &xs)
        })
    }

    /// String getters and setters: the pointers are checked, the values never read or
    /// written (the instance refuses every String value reference it does not have).
    pub unsafe fn strings<S: Slave>(
        c: Component,
        func: &str,
        get: bool,
        vr: *const c_uint,
        n: usize,
        value_is_null: bool,
    ) -> c_int {
        guard::<S>(c, func, |inst| {
            let vrs = match slice(inst, func, "vr", vr, n) {
                Ok(s) => s,
                Err(s) => return s,
            };
            if n > 0 && value_is_null {
                return null(inst, func, "value");
            }
            if get {
                inst.get(func, Access::String, vrs, &mut vec![0.0; n])
            } else {
                inst.set(func, Access::String, vrs, &vec![0.0; n])
            }
        })
    }

    pub unsafe fn get_fmu_state<S: Slave>(c: Component, state: *mut StateHandle) -> c_int {
        const F: &str = "fmi2GetFMUstate";
        guard::<S>(c, F, |inst| {
            if state.is_null() {
                return null(inst, F, "FMUstate");
            }
            let existing = (!(*state).is_null()).then_some(*state);
            put(state, inst.get_state(existing))
        })
    }

    pub unsafe fn set_fmu_state<S: Slave>(c: Component, state: StateHandle) -> c_int {
        const F: &str = "fmi2SetFMUstate";
        guard::<S>(c, F, |inst| {
            if state.is_null() {
                return null(inst, F, "FMUstate");
            }
            inst.set_state(state)
        })
    }

    pub unsafe fn free_fmu_state<S: Slave>(c: Component, state: *mut StateHandle) -> c_int {
        guard::<S>(c, "fmi2FreeFMUstate", |inst| {
            if state.is_null() || (*state).is_null() {
                return Status::Ok;
            }
            let s = inst.free_state(*state);
            if s == Status::Ok {
                *state = std::ptr::null_mut();
            }
            s
        })
    }

    pub unsafe fn serialized_fmu_state_size<S: Slave>(
        c: Component,
        state: StateHandle,
        size: *mut usize,
    ) -> c_int {
        const F: &str = "fmi2SerializedFMUstateSize";
        guard::<S>(c, F, |inst| {
            if state.is_null() || size.is_null() {
                return null(inst, F, "FMUstate or size");
            }
            put(size, inst.serialized_state_size(state))
        })
    }

    pub unsafe fn serialize_fmu_state<S: Slave>(
        c: Component,
        state: StateHandle,
        bytes: *mut c_char,
        size: usize,
    ) -> c_int {
        const F: &str = "fmi2SerializeFMUstate";
        guard::<S>(c, F, |inst| {
            if state.is_null() || bytes.is_null() {
                return null(inst, F, "FMUstate or serializedState");
            }
            match inst.serialize_state(state) {
                Ok(b) if b.len() <= size => {
                    std::ptr::copy_nonoverlapping(b.as_ptr(), bytes as *mut u8, b.len());
                    Status::Ok
                }
                Ok(b) => inst.error(
                    F,
                    format!(
                        "the buffer holds {size} bytes; the state needs {} (fmi2SerializedFMUstateSize)",
                        b.len()
                    ),
                ),
                Err(s) => s,
            }
        })
    }

    pub unsafe fn deserialize_fmu_state<S: Slave>(
        c: Component,
        bytes: *const c_char,
        size: usize,
        state: *mut StateHandle,
    ) -> c_int {
        const F: &str = "fmi2DeSerializeFMUstate";
        guard::<S>(c, F, |inst| {
            if state.is_null() {
                return null(inst, F, "FMUstate");
            }
            let b = match slice(inst, F, "serializedState", bytes as *const u8, size) {
                Ok(b) => b,
                Err(s) => return s,
            };
            let existing = (!(*state).is_null()).then_some(*state);
            put(state, inst.deserialize_state(b, existing))
        })
    }

    pub unsafe fn refuse<S: Slave>(c: Component, func: &str, why: &str) -> c_int {
        guard::<S>(c, func, |inst| inst.error(func, why.to_string()))
    }

    /// A status this slave cannot give: fmi2Discard, logged with `why`.
    pub unsafe fn unavailable<S: Slave>(c: Component, func: &str, why: &str) -> c_int {
        guard::<S>(c, func, |inst| inst.unavailable(func, why.to_string()))
    }

    pub unsafe fn set_real_input_derivatives<S: Slave>(
        c: Component,
        vr: *const c_uint,
        n: usize,
        order: *const c_int,
        value: *const f64,
    ) -> c_int {
        const F: &str = "fmi2SetRealInputDerivatives";
        guard::<S>(c, F, |inst| {
            let (vrs, orders, xs) = match (
                slice(inst, F, "vr", vr, n),
                slice(inst, F, "order", order, n),
                slice(inst, F, "value", value, n),
            ) {
                (Ok(a), Ok(b), Ok(c)) => (a, b, c),
                _ => return Status::Error,
            };
            inst.set_input_derivatives(vrs, orders, xs)
        })
    }

    pub unsafe fn get_real_output_derivatives<S: Slave>(c: Component, n: usize) -> c_int {
        const F: &str = "fmi2GetRealOutputDerivatives";
        guard::<S>(c, F, |inst| {
            if n == 0 {
                return Status::Ok;
            }
            inst.error(
                F,
                "output derivatives are not provided (maxOutputDerivativeOrder = 0)".into(),
            )
        })
    }

    pub unsafe fn do_step<S: Slave>(c: Component, t: f64, h: f64) -> c_int {
        guard::<S>(c, "fmi2DoStep", |inst| inst.do_step(t, h))
    }

    pub unsafe fn get_real_status<S: Slave>(c: Component, kind: c_int, value: *mut f64) -> c_int {
        const F: &str = "fmi2GetRealStatus";
        guard::<S>(c, F, |inst| {
            if value.is_null() {
                return null(inst, F, "value");
            }
            if kind != LAST_SUCCESSFUL_TIME {
                return inst.unavailable(
                    F,
                    format!("status kind {kind} is not a Real status (fmi2LastSuccessfulTime = 2)"),
                );
            }
            put(value, inst.last_successful_time(F))
        })
    }

    pub unsafe fn get_boolean_status<S: Slave>(
        c: Component,
        kind: c_int,
        value: *mut c_int,
    ) -> c_int {
        const F: &str = "fmi2GetBooleanStatus";
        guard::<S>(c, F, |inst| {
            if value.is_null() {
                return null(inst, F, "value");
            }
            if kind != TERMINATED {
                return inst.unavailable(
                    F,
                    format!("status kind {kind} is not a Boolean status (fmi2Terminated = 3)"),
                );
            }
            put(value, inst.terminated(F).map(|t| t as c_int))
        })
    }
}

/// Define the 34 exported `fmi2*` functions of a cdylib for the instance type `$t`
/// (a [`Slave`]). Invoke it once, at the crate root or in a module of the cdylib.
#[macro_export]
macro_rules! export_fmi2 {
    ($t:ty) => {
        const _: () = {
            use ::std::ffi::{c_char, c_int, c_uint};
            use $crate::ffi::{self as f, CallbackFunctions, Component};
            use $crate::{Access, StateHandle};

            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                f::types_platform()
            }
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                f::version()
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: Component,
                on: c_int,
                n: usize,
                cats: *const *const c_char,
            ) -> c_int {
                f::set_debug_logging::<$t>(c, on, n, cats)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: *const c_char,
                fmu_type: c_int,
                guid: *const c_char,
                resources: *const c_char,
                functions: *const CallbackFunctions,
                _visible: c_int,
                logging_on: c_int,
            ) -> Component {
                f::instantiate::<$t>(name, fmu_type, guid, resources, functions, logging_on)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
                f::free_instance::<$t>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: Component,
                tol_defined: c_int,
                tol: f64,
                start: f64,
                stop_defined: c_int,
                stop: f64,
            ) -> c_int {
                f::setup_experiment::<$t>(c, tol_defined, tol, start, stop_defined, stop)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> c_int {
                f::enter_initialization_mode::<$t>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> c_int {
                f::exit_initialization_mode::<$t>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: Component) -> c_int {
                f::terminate::<$t>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: Component) -> c_int {
                f::reset::<$t>(c)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: Component,
                vr: *const c_uint,
                n: usize,
                v: *mut f64,
            ) -> c_int {
                f::get_values::<$t, f64>(c, "fmi2GetReal", Access::Real, vr, n, v, |x| x)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: Component,
                vr: *const c_uint,
                n: usize,
                v: *mut c_int,
            ) -> c_int {
                f::get_values::<$t, c_int>(c, "fmi2GetInteger", Access::Integer, vr, n, v, |x| {
                    x as c_int
                })
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: Component,
                vr: *const c_uint,
                n: usize,
                v: *mut c_int,
            ) -> c_int {
                f::get_values::<$t, c_int>(c, "fmi2GetBoolean", Access::Boolean, vr, n, v, |x| {
                    (x != 0.0) as c_int
                })
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: Component,
                vr: *const c_uint,
                n: usize,
                v: *mut *const c_char,
            ) -> c_int {
                f::strings::<$t>(c, "fmi2GetString", true, vr, n, v.is_null())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: Component,
                vr: *const c_uint,
                n: usize,
                v: *const f64,
            ) -> c_int {
                f::set_values::<$t, f64>(c, "fmi2SetReal", Access::Real, vr, n, v, |x| x)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: Component,
                vr: *const c_uint,
                n: usize,
                v: *const c_int,
            ) -> c_int {
                f::set_values::<$t, c_int>(c, "fmi2SetInteger", Access::Integer, vr, n, v, |x| {
                    x as f64
                })
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: Component,
                vr: *const c_uint,
                n: usize,
                v: *const c_int,
            ) -> c_int {
                f::set_values::<$t, c_int>(c, "fmi2SetBoolean", Access::Boolean, vr, n, v, |x| {
                    (x != 0) as i32 as f64
                })
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: Component,
                vr: *const c_uint,
                n: usize,
                v: *const *const c_char,
            ) -> c_int {
                f::strings::<$t>(c, "fmi2SetString", false, vr, n, v.is_null())
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, s: *mut StateHandle) -> c_int {
                f::get_fmu_state::<$t>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, s: StateHandle) -> c_int {
                f::set_fmu_state::<$t>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, s: *mut StateHandle) -> c_int {
                f::free_fmu_state::<$t>(c, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: Component,
                s: StateHandle,
                size: *mut usize,
            ) -> c_int {
                f::serialized_fmu_state_size::<$t>(c, s, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: Component,
                s: StateHandle,
                bytes: *mut c_char,
                size: usize,
            ) -> c_int {
                f::serialize_fmu_state::<$t>(c, s, bytes, size)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: Component,
                bytes: *const c_char,
                size: usize,
                s: *mut StateHandle,
            ) -> c_int {
                f::deserialize_fmu_state::<$t>(c, bytes, size, s)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: Component,
                _u: *const c_uint,
                _nu: usize,
                _k: *const c_uint,
                _nk: usize,
                _dvk: *const f64,
                _dvu: *mut f64,
            ) -> c_int {
                f::refuse::<$t>(
                    c,
                    "fmi2GetDirectionalDerivative",
                    "directional derivatives are not provided (providesDirectionalDerivative = false)",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: Component,
                vr: *const c_uint,
                n: usize,
                order: *const c_int,
                v: *const f64,
            ) -> c_int {
                f::set_real_input_derivatives::<$t>(c, vr, n, order, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: Component,
                _vr: *const c_uint,
                n: usize,
                _order: *const c_int,
                _v: *mut f64,
            ) -> c_int {
                f::get_real_output_derivatives::<$t>(c, n)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(c: Component, t: f64, h: f64, _no_prior: c_int) -> c_int {
                f::do_step::<$t>(c, t, h)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> c_int {
                f::refuse::<$t>(
                    c,
                    "fmi2CancelStep",
                    "no asynchronous step is running (doStep always completes or fails before it returns)",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(c: Component, _kind: c_int, _v: *mut c_int) -> c_int {
                f::unavailable::<$t>(
                    c,
                    "fmi2GetStatus",
                    "fmi2DoStepStatus is only defined for asynchronous steps, which this FMU does not run",
                )
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, v: *mut f64) -> c_int {
                f::get_real_status::<$t>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: Component,
                _kind: c_int,
                _v: *mut c_int,
            ) -> c_int {
                f::unavailable::<$t>(c, "fmi2GetIntegerStatus", "there are no Integer statuses")
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: Component,
                kind: c_int,
                v: *mut c_int,
            ) -> c_int {
                f::get_boolean_status::<$t>(c, kind, v)
            }
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: Component,
                _kind: c_int,
                _v: *mut *const c_char,
            ) -> c_int {
                f::unavailable::<$t>(
                    c,
                    "fmi2GetStringStatus",
                    "there is no pending asynchronous step",
                )
            }
        };
    };
}
