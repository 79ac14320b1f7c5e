//! The exported FMI 2.0 functions (all 34 of the common and Co-Simulation interface).
//!
//! Each one checks its pointers (a null pointer is named in the logged message), turns the C
//! arguments into slices and runs the instance method inside `catch_unwind`, so no panic
//! crosses the C boundary: a panic is logged and leaves the instance in the Error state.

use super::instance::{FmuState, Instance, Status};
use super::model::{self, Kind};
use super::uri;
use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

type Component = *mut c_void;
type Env = *mut c_void;
type FmuStatePtr = *mut c_void;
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
/// Marks a live component (a cheap guard against stale or foreign pointers).
const MAGIC: u64 = 0x6862_7366_7261_6331;

struct Wrapper {
    magic: u64,
    inst: Instance,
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
unsafe fn instance<'a>(c: Component) -> Option<&'a mut Instance> {
    if c.is_null() {
        return None;
    }
    let w = &mut *(c as *mut Wrapper);
    (w.magic == MAGIC).then_some(&mut w.inst)
}

/// Run `body` on the instance behind `c`, catching panics.
fn guard(c: Component, func: &str, body: impl FnOnce(&mut Instance) -> Status) -> c_int {
    let Some(inst) = (unsafe { instance(c) }) else {
        return ERR;
    };
    let ptr: *mut Instance = inst;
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
unsafe fn slice<'a, T>(
    inst: &Instance,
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

unsafe fn slice_mut<'a, T>(
    inst: &Instance,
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
    if p.is_null() {
        None
    } else {
        Some(CStr::from_ptr(p).to_string_lossy().into_owned())
    }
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

// ------------------------------------------------------------------ inquiry

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Component,
    logging_on: c_int,
    n: usize,
    categories: *const *const c_char,
) -> c_int {
    const F: &str = "fmi2SetDebugLogging";
    guard(c, F, |inst| {
        let cats = match slice(inst, F, "categories", categories, n) {
            Ok(s) => s,
            Err(s) => return s,
        };
        let mut names = Vec::with_capacity(n);
        for &p in cats {
            match cstr(p) {
                Some(s) => names.push(s),
                None => return inst.error(F, "a category is a null pointer"),
            }
        }
        inst.set_debug_logging(logging_on != 0, &names)
    })
}

// ------------------------------------------------------------------ life cycle

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> Component {
    let r = catch_unwind(AssertUnwindSafe(|| {
        instantiate(
            instance_name,
            fmu_type,
            guid,
            resource_location,
            functions,
            logging_on,
        )
    }));
    r.unwrap_or(std::ptr::null_mut())
}

unsafe fn instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    logging_on: c_int,
) -> Component {
    let name = cstr(instance_name).unwrap_or_default();
    let (logger, env) = if functions.is_null() {
        (None, 0usize)
    } else {
        (
            (*functions).logger,
            (*functions).component_environment as usize,
        )
    };
    let cname = to_c(&name);
    let log = Box::new(move |status: Status, category: &str, msg: &str| {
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
    let refuse = |msg: &str| -> Component {
        log(
            Status::Error,
            "logStatusError",
            &format!("fmi2Instantiate: {msg}"),
        );
        std::ptr::null_mut()
    };
    if functions.is_null() {
        return std::ptr::null_mut();
    }
    if name.trim().is_empty() {
        return refuse("instanceName must be a non-empty string");
    }
    if fmu_type != 1 {
        return refuse(&format!(
            "fmuType = {fmu_type}: this FMU implements Co-Simulation (fmi2CoSimulation = 1) only"
        ));
    }
    match cstr(guid) {
        Some(g) if g == model::GUID => {}
        Some(g) => {
            return refuse(&format!(
            "GUID {g} does not match this FMU's {} (a modelDescription.xml from another build?)",
            model::GUID
        ))
        }
        None => return refuse("fmuGUID is a null pointer"),
    }
    let resources = match cstr(resource_location) {
        None => None,
        Some(u) if u.is_empty() => None,
        Some(u) => match uri::file_uri_to_path(&u) {
            Ok(p) => Some(p),
            Err(e) => {
                log(
                    Status::Warning,
                    "logStatusWarning",
                    &format!("fmi2Instantiate: {e}; the shipped sample will not be used"),
                );
                None
            }
        },
    };
    let inst = Instance::new(&name, resources, log, logging_on != 0);
    Box::into_raw(Box::new(Wrapper { magic: MAGIC, inst })) as Component
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Component) {
    if instance(c).is_none() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let mut w = Box::from_raw(c as *mut Wrapper);
        w.magic = 0;
        // dropping the instance drops its simulation and joins its worker threads
        drop(w);
    }));
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Component,
    tolerance_defined: c_int,
    tolerance: f64,
    start_time: f64,
    stop_time_defined: c_int,
    stop_time: f64,
) -> c_int {
    guard(c, "fmi2SetupExperiment", |inst| {
        inst.setup_experiment(
            (tolerance_defined != 0).then_some(tolerance),
            start_time,
            (stop_time_defined != 0).then_some(stop_time),
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Component) -> c_int {
    guard(c, "fmi2EnterInitializationMode", |i| {
        i.enter_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Component) -> c_int {
    guard(c, "fmi2ExitInitializationMode", |i| {
        i.exit_initialization_mode()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Component) -> c_int {
    guard(c, "fmi2Terminate", |i| i.terminate())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Component) -> c_int {
    guard(c, "fmi2Reset", |i| i.reset())
}

// ------------------------------------------------------------------ values

unsafe fn get_values<T: Copy>(
    c: Component,
    func: &str,
    kind: Kind,
    vr: *const c_uint,
    n: usize,
    value: *mut T,
    conv: impl Fn(f64) -> T,
) -> c_int {
    guard(c, func, |inst| {
        let vrs = match slice(inst, func, "vr", vr, n) {
            Ok(s) => s,
            Err(s) => return s,
        };
        let out = match slice_mut(inst, func, "value", value, n) {
            Ok(s) => s,
            Err(s) => return s,
        };
        let mut tmp = vec![0.0; n];
        let s = inst.get(func, kind, vrs, &mut tmp);
        if s == Status::Ok {
            for (o, x) in out.iter_mut().zip(tmp) {
                *o = conv(x);
            }
        }
        s
    })
}

unsafe fn set_values<T: Copy>(
    c: Component,
    func: &str,
    kind: Kind,
    vr: *const c_uint,
    n: usize,
    value: *const T,
    conv: impl Fn(T) -> f64,
) -> c_int {
    guard(c, func, |inst| {
        let vrs = match slice(inst, func, "vr", vr, n) {
            Ok(s) => s,
            Err(s) => return s,
        };
        let xs = match slice(inst, func, "value", value, n) {
            Ok(s) => s,
            Err(s) => return s,
        };
        let xs: Vec<f64> = xs.iter().map(|&x| conv(x)).collect();
        inst.set(func, kind, vrs, &xs)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: Component,
    vr: *const c_uint,
    n: usize,
    value: *mut f64,
) -> c_int {
    get_values(c, "fmi2GetReal", Kind::Real, vr, n, value, |x| x)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Component,
    vr: *const c_uint,
    n: usize,
    value: *mut c_int,
) -> c_int {
    get_values(c, "fmi2GetInteger", Kind::Integer, vr, n, value, |x| {
        x as c_int
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Component,
    vr: *const c_uint,
    n: usize,
    value: *mut c_int,
) -> c_int {
    get_values(c, "fmi2GetBoolean", Kind::Boolean, vr, n, value, |x| {
        (x != 0.0) as c_int
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Component,
    vr: *const c_uint,
    n: usize,
    value: *mut *const c_char,
) -> c_int {
    const F: &str = "fmi2GetString";
    guard(c, F, |inst| {
        let vrs = match slice(inst, F, "vr", vr, n) {
            Ok(s) => s,
            Err(s) => return s,
        };
        if n > 0 && value.is_null() {
            return inst.error(F, "value is a null pointer");
        }
        // this FMU has no String variables: every value reference is unknown
        inst.get(F, Kind::String, vrs, &mut vec![0.0; n])
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Component,
    vr: *const c_uint,
    n: usize,
    value: *const f64,
) -> c_int {
    set_values(c, "fmi2SetReal", Kind::Real, vr, n, value, |x| x)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Component,
    vr: *const c_uint,
    n: usize,
    value: *const c_int,
) -> c_int {
    set_values(c, "fmi2SetInteger", Kind::Integer, vr, n, value, |x| {
        x as f64
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Component,
    vr: *const c_uint,
    n: usize,
    value: *const c_int,
) -> c_int {
    set_values(c, "fmi2SetBoolean", Kind::Boolean, vr, n, value, |x| {
        (x != 0) as i32 as f64
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Component,
    vr: *const c_uint,
    n: usize,
    value: *const *const c_char,
) -> c_int {
    const F: &str = "fmi2SetString";
    guard(c, F, |inst| {
        let vrs = match slice(inst, F, "vr", vr, n) {
            Ok(s) => s,
            Err(s) => return s,
        };
        if n > 0 && value.is_null() {
            return inst.error(F, "value is a null pointer");
        }
        inst.set(F, Kind::String, vrs, &vec![0.0; n])
    })
}

// ------------------------------------------------------------------ FMU state

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Component, state: *mut FmuStatePtr) -> c_int {
    const F: &str = "fmi2GetFMUstate";
    guard(c, F, |inst| {
        if state.is_null() {
            return inst.error(F, "FMUstate is a null pointer");
        }
        let existing = (!(*state).is_null()).then_some(*state as *const FmuState);
        put(state, inst.get_state(existing).map(|p| p as FmuStatePtr))
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Component, state: FmuStatePtr) -> c_int {
    const F: &str = "fmi2SetFMUstate";
    guard(c, F, |inst| {
        if state.is_null() {
            return inst.error(F, "FMUstate is a null pointer");
        }
        inst.set_state(state as *const FmuState)
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: Component, state: *mut FmuStatePtr) -> c_int {
    const F: &str = "fmi2FreeFMUstate";
    guard(c, F, |inst| {
        if state.is_null() || (*state).is_null() {
            return Status::Ok;
        }
        let s = inst.free_state(*state as *const FmuState);
        if s == Status::Ok {
            *state = std::ptr::null_mut();
        }
        s
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Component,
    state: FmuStatePtr,
    size: *mut usize,
) -> c_int {
    const F: &str = "fmi2SerializedFMUstateSize";
    guard(c, F, |inst| {
        if state.is_null() || size.is_null() {
            return inst.error(F, "FMUstate or size is a null pointer");
        }
        put(
            size,
            inst.serialize_state(state as *const FmuState)
                .map(|b| b.len()),
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Component,
    state: FmuStatePtr,
    bytes: *mut c_char,
    size: usize,
) -> c_int {
    const F: &str = "fmi2SerializeFMUstate";
    guard(c, F, |inst| {
        if state.is_null() || bytes.is_null() {
            return inst.error(F, "FMUstate or serializedState is a null pointer");
        }
        match inst.serialize_state(state as *const FmuState) {
            Ok(b) if b.len() <= size => {
                std::ptr::copy_nonoverlapping(b.as_ptr(), bytes as *mut u8, b.len());
                Status::Ok
            }
            Ok(b) => inst.error(
                F,
                format!("the buffer holds {size} bytes; the state needs {} (fmi2SerializedFMUstateSize)", b.len()),
            ),
            Err(s) => s,
        }
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Component,
    bytes: *const c_char,
    size: usize,
    state: *mut FmuStatePtr,
) -> c_int {
    const F: &str = "fmi2DeSerializeFMUstate";
    guard(c, F, |inst| {
        if state.is_null() {
            return inst.error(F, "FMUstate is a null pointer");
        }
        let b = match slice(inst, F, "serializedState", bytes as *const u8, size) {
            Ok(b) => b,
            Err(s) => return s,
        };
        let existing = (!(*state).is_null()).then_some(*state as *const FmuState);
        put(
            state,
            inst.deserialize_state(b, existing)
                .map(|p| p as FmuStatePtr),
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Component,
    _unknown: *const c_uint,
    _n_unknown: usize,
    _known: *const c_uint,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> c_int {
    const F: &str = "fmi2GetDirectionalDerivative";
    guard(c, F, |inst| {
        inst.error(
            F,
            "directional derivatives are not provided (providesDirectionalDerivative = false)",
        )
    })
}

// ------------------------------------------------------------------ Co-Simulation

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Component,
    vr: *const c_uint,
    n: usize,
    order: *const c_int,
    value: *const f64,
) -> c_int {
    const F: &str = "fmi2SetRealInputDerivatives";
    guard(c, F, |inst| {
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

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Component,
    _vr: *const c_uint,
    n: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> c_int {
    const F: &str = "fmi2GetRealOutputDerivatives";
    guard(c, F, |inst| {
        if n == 0 {
            return Status::Ok;
        }
        inst.error(
            F,
            "output derivatives are not provided (maxOutputDerivativeOrder = 0)",
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(c: Component, t: f64, h: f64, _no_set_prior: c_int) -> c_int {
    guard(c, "fmi2DoStep", |inst| inst.do_step(t, h))
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Component) -> c_int {
    const F: &str = "fmi2CancelStep";
    guard(c, F, |inst| {
        inst.error(
            F,
            "no asynchronous step is running (doStep always completes or fails before it returns)",
        )
    })
}

const LAST_SUCCESSFUL_TIME: c_int = 2;
const TERMINATED: c_int = 3;

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: Component, _kind: c_int, _value: *mut c_int) -> c_int {
    const F: &str = "fmi2GetStatus";
    guard(c, F, |inst| {
        inst.error(
            F,
            "fmi2DoStepStatus is only defined for asynchronous steps, which this FMU does not run",
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: Component, kind: c_int, value: *mut f64) -> c_int {
    const F: &str = "fmi2GetRealStatus";
    guard(c, F, |inst| {
        if value.is_null() {
            return inst.error(F, "value is a null pointer");
        }
        if kind != LAST_SUCCESSFUL_TIME {
            return inst.error(
                F,
                format!("status kind {kind} is not a Real status (fmi2LastSuccessfulTime = 2)"),
            );
        }
        put(value, inst.last_successful_time(F))
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Component,
    kind: c_int,
    _value: *mut c_int,
) -> c_int {
    const F: &str = "fmi2GetIntegerStatus";
    guard(c, F, |inst| {
        inst.error(
            F,
            format!("status kind {kind}: there are no Integer statuses"),
        )
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Component,
    kind: c_int,
    value: *mut c_int,
) -> c_int {
    const F: &str = "fmi2GetBooleanStatus";
    guard(c, F, |inst| {
        if value.is_null() {
            return inst.error(F, "value is a null pointer");
        }
        if kind != TERMINATED {
            return inst.error(
                F,
                format!("status kind {kind} is not a Boolean status (fmi2Terminated = 3)"),
            );
        }
        put(value, inst.terminated(F).map(|t| t as c_int))
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Component,
    kind: c_int,
    _value: *mut *const c_char,
) -> c_int {
    const F: &str = "fmi2GetStringStatus";
    guard(c, F, |inst| {
        inst.error(
            F,
            format!("status kind {kind}: there is no pending asynchronous step"),
        )
    })
}
