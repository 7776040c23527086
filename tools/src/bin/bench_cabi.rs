//! C-ABI benchmark harness: loads the packaged FMU's shared library with `dlopen`, as
//! a host does, and times fmi2SetReal + fmi2DoStep + fmi2GetReal, instantiate + free,
//! memory per live instance and the parallel speed-up; medians and min–max, JSON out.
//!
//! It shares only the FMI 2.0 C types (`dynamic_stall::fmi2::types`) with the library:
//! it sees the FMU through the `.so` and `modelDescription.xml`, as a host does.
//! Per-call times are thread CPU time (the machine is shared), the speed-up wall time.
//!
//! ```text
//! bench_cabi [--fmu PATH]... [--repeats N] [--sample-ms MS] [--json FILE] [--quick]
//! bench_cabi --callgrind-steps N [--model M] [--case C] [--rates R] [--fmu PATH]
//! bench_cabi --callgrind-calls N [--model M] [--case C] [--fmu PATH]
//! ```
//! `--fmu` is a `.fmu` (unzipped under `target/bench/`), an unzipped FMU folder, or a
//! `.so` (with `--model-description XML`, default
//! `modelDescription/DynamicStall/modelDescription.xml`); default
//! `target/fmu/DynamicStall.fmu`. Several `--fmu` compare builds side by side: their step
//! samples are interleaved in one run, and the JSON rows carry each one's label.
//! `--callgrind-steps` runs only the stepping loop (`callgrind_loop`, for
//! `valgrind --tool=callgrind --collect-atstart=no --toggle-collect='*callgrind_loop*'`).
//! Model Exchange (issue 12): `me_get_derivatives` (fmi2SetReal of the 8 inputs +
//! fmi2SetContinuousStates + fmi2GetDerivatives, inputs and states of the case's trajectory),
//! `dd_cs_feedthrough` and `dd_me_column` (one fmi2GetDirectionalDerivative each), with
//! `cabi_step` timed in the same repeats and the ratios; `--callgrind-calls` runs only their
//! loops (`callgrind_call_*`, for `--toggle-collect='*callgrind_call_*'`).
//! FMI 3.0 arrays (issue 13): `fmi3_station_step` at 1, 8, 32 and 128 stations (one instance of
//! the FMI 3 archive `--fmi3`, stations set in configuration mode; per step fmi3SetFloat64 of every
//! station's 8 inputs, fmi3DoStep, fmi3GetFloat64 of every station's CL, CM, CD), with the FMI 2
//! single-station `cabi_step` timed in the same repeats, the ratio, and the host's C calls per step;
//! `--callgrind-fmi3 N --stations S` runs only that loop (`callgrind_fmi3_loop`).
//! `bench_cabi --help` lists every option with its default and unit.
//!
//! `unsafe` is confined to the calls across the C ABI (dlopen/dlsym, the FMU's functions,
//! libc's clocks and allocator), each block with the condition it relies on.

use std::ffi::{c_void, CStr, CString};
use std::os::raw::c_int;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use clap::Parser;
use dynamic_stall::fmi2::types::{
    fmi2Boolean, fmi2CallbackFunctions, fmi2Component, fmi2ComponentEnvironment, fmi2Byte, fmi2EventInfo, fmi2FMUstate,
    fmi2Integer, fmi2Real, fmi2Status, fmi2String, fmi2ValueReference, FMI2_CO_SIMULATION, FMI2_FALSE,
    FMI2_MODEL_EXCHANGE, FMI2_TRUE,
};
use dynamic_stall_tools::cli::{self, count, ModelName, RatesName};

// ------------------------------------------------------------------ the FMI 2.0 C types
//
// The types of the FMI 2.0 headers come from the FMU crate (`dynamic_stall::fmi2::types`);
// the function pointer types of the calls below (fmi2FunctionTypes.h's `fmi2...TYPE`) are
// not among them and are written out in `Api`, in terms of those types.

/// The variadic fmi2CallbackLogger function type (the `Option`'s content).
type LoggerFn = unsafe extern "C" fn(
    fmi2ComponentEnvironment,
    fmi2String,
    fmi2Status,
    fmi2String,
    fmi2String,
    ...
);

const FMI2_OK: fmi2Status = fmi2Status::fmi2OK;

/// Prints what the FMU logs (the benchmark enables no debug logging: only warnings
/// and errors arrive). Declared without the variadic tail: on the C ABI a
/// non-variadic callee receives the fixed arguments unchanged; the FMU escapes '%'.
unsafe extern "C" fn logger(
    _env: fmi2ComponentEnvironment,
    name: fmi2String,
    status: fmi2Status,
    category: fmi2String,
    message: fmi2String,
) {
    // SAFETY: the FMU passes NUL-terminated strings (or null) that live during the call.
    let text = |p: fmi2String| if p.is_null() { "".into() } else { unsafe { CStr::from_ptr(p) }.to_string_lossy() };
    eprintln!("bench_cabi: FMU {} [{}] {status:?}: {}", text(name), text(category), text(message));
}

unsafe extern "C" fn allocate(n: usize, size: usize) -> *mut c_void {
    libc::calloc(n, size)
}

unsafe extern "C" fn free(p: *mut c_void) {
    libc::free(p)
}

static CALLBACKS: SyncCallbacks = SyncCallbacks(fmi2CallbackFunctions {
    // SAFETY: the same fixed arguments; no variadic argument is read (see `logger`).
    logger: Some(unsafe {
        std::mem::transmute::<
            unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String),
            LoggerFn,
        >(logger)
    }),
    allocate_memory: Some(allocate),
    free_memory: Some(free),
    step_finished: None,
    component_environment: std::ptr::null_mut(),
});

struct SyncCallbacks(fmi2CallbackFunctions);
// SAFETY: read-only after construction; the environment pointer is null.
unsafe impl Sync for SyncCallbacks {}

/// The exported functions the benchmark calls (fmi2FunctionTypes.h: fmi2InstantiateTYPE, …).
#[derive(Clone, Copy)]
struct Api {
    instantiate: unsafe extern "C" fn(
        fmi2String,
        fmi2Type,
        fmi2String,
        fmi2String,
        *const fmi2CallbackFunctions,
        fmi2Boolean,
        fmi2Boolean,
    ) -> fmi2Component,
    free_instance: unsafe extern "C" fn(fmi2Component),
    setup_experiment:
        unsafe extern "C" fn(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real) -> fmi2Status,
    enter_initialization_mode: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    exit_initialization_mode: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    terminate: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    set_real: unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Real) -> fmi2Status,
    get_real: unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Real) -> fmi2Status,
    set_integer:
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Integer) -> fmi2Status,
    get_integer: unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Integer) -> fmi2Status,
    do_step: unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status,
}

/// The Model Exchange, FMU-state and directional-derivative functions (issue 12): absent from
/// older builds, so that `--fmu old.so --fmu new.so` still compares their steps.
#[derive(Clone, Copy)]
struct MeApi {
    get_fmu_state: unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
    set_fmu_state: unsafe extern "C" fn(fmi2Component, fmi2FMUstate) -> fmi2Status,
    free_fmu_state: unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
    serialized_fmu_state_size: unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut usize) -> fmi2Status,
    serialize_fmu_state: unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut fmi2Byte, usize) -> fmi2Status,
    de_serialize_fmu_state: unsafe extern "C" fn(fmi2Component, *const fmi2Byte, usize, *mut fmi2FMUstate) -> fmi2Status,
    new_discrete_states: unsafe extern "C" fn(fmi2Component, *mut fmi2EventInfo) -> fmi2Status,
    enter_continuous_time_mode: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    set_continuous_states: unsafe extern "C" fn(fmi2Component, *const fmi2Real, usize) -> fmi2Status,
    get_derivatives: unsafe extern "C" fn(fmi2Component, *mut fmi2Real, usize) -> fmi2Status,
    get_event_indicators: unsafe extern "C" fn(fmi2Component, *mut fmi2Real, usize) -> fmi2Status,
    get_directional_derivative: unsafe extern "C" fn(
        fmi2Component,
        *const fmi2ValueReference,
        usize,
        *const fmi2ValueReference,
        usize,
        *const fmi2Real,
        *mut fmi2Real,
    ) -> fmi2Status,
}

/// Model Exchange as the model description declares it: the 8 continuous states and their
/// derivatives (value references, in the order of `ModelStructure/Derivatives`).
struct Me {
    api: MeApi,
    states: [fmi2ValueReference; 8],
    derivatives: [fmi2ValueReference; 8],
}

/// The names of DynamicStall's continuous states and of their derivatives (docs/model-exchange.md).
const STATE_NAMES: [&str; 8] = [
    "lift_circulatory_state",
    "lift_circulatory_aux",
    "lift_stall_state",
    "lift_stall_rate",
    "moment_stall_state",
    "moment_stall_rate",
    "drag_stall_state",
    "drag_stall_rate",
];
const DERIVATIVE_NAMES: [&str; 8] = [
    "lift_circulatory_rate",
    "der(lift_circulatory_aux)",
    "lift_stall_rate",
    "der(lift_stall_rate)",
    "moment_stall_rate",
    "der(moment_stall_rate)",
    "drag_stall_rate",
    "der(drag_stall_rate)",
];

/// fmi2Type: the `fmuType` argument of fmi2Instantiate (an int-sized C enum; the
/// values are `FMI2_MODEL_EXCHANGE`, `FMI2_CO_SIMULATION` of the FMU crate's types).
#[allow(non_camel_case_types)] // the name of the FMI 2.0 header
type fmi2Type = c_int;

/// One loaded FMU binary with what the model description says about it.
struct Fmu {
    label: String,
    api: Api,
    guid: CString,
    resource_uri: Option<CString>,
    vr: Vrs,
    /// None when the model description has no `<ModelExchange>` or the binary lacks its functions.
    me: Option<Me>,
}

/// The value references the benchmark uses, looked up by name in the model description.
#[derive(Clone, Copy)]
struct Vrs {
    inputs: [fmi2ValueReference; 8],
    sampled_inputs: [fmi2ValueReference; 3],
    outputs: [fmi2ValueReference; 3],
    model: fmi2ValueReference,
    rates: fmi2ValueReference,
    substeps: fmi2ValueReference,
}

/// A failed run: `error: bench_cabi: {msg}`, exit code 1.
fn fail(msg: impl std::fmt::Display) -> ! {
    cli::run_failed(format!("bench_cabi: {msg}"));
    std::process::exit(1)
}

/// The value of attribute `name` in the start tag `tag` (the text after `<Tag`).
fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let start = tag.find(&key)? + key.len();
    let len = tag[start..].find('"')?;
    Some(&tag[start..start + len])
}

/// The start tags `<element ...>` of a document.
fn start_tags<'a>(xml: &'a str, element: &str) -> Vec<&'a str> {
    let open = format!("<{element}");
    let mut tags = Vec::new();
    let mut rest = xml;
    while let Some(i) = rest.find(&open) {
        let after = &rest[i + open.len()..];
        if after.starts_with(|c: char| c.is_whitespace() || c == '>') {
            let end = after.find('>').unwrap_or(after.len());
            tags.push(&after[..end]);
        }
        rest = after;
    }
    tags
}

/// The value reference of each variable, by name.
type Variables = Vec<(String, fmi2ValueReference)>;

/// GUID, CoSimulation model identifier and the value reference of each named variable.
fn read_model_description(xml: &str) -> Result<(String, String, Variables), String> {
    let root = start_tags(xml, "fmiModelDescription").into_iter().next().ok_or("no <fmiModelDescription>")?;
    let guid = attribute(root, "guid").ok_or("no guid attribute")?.to_string();
    let cs = start_tags(xml, "CoSimulation").into_iter().next().ok_or("no <CoSimulation>")?;
    let id = attribute(cs, "modelIdentifier").ok_or("no modelIdentifier")?.to_string();
    let mut vars = Vec::new();
    for tag in start_tags(xml, "ScalarVariable") {
        let name = attribute(tag, "name").ok_or("a ScalarVariable without name")?;
        let vr = attribute(tag, "valueReference")
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| format!("variable {name} has no valid valueReference"))?;
        vars.push((name.to_string(), vr));
    }
    Ok((guid, id, vars))
}

/// Unzips `fmu` under `target/bench/<stem>/` (fresh each run) and returns the folder.
fn unzip(fmu: &Path) -> PathBuf {
    let stem = fmu.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "fmu".into());
    unzip_to(fmu, &format!("{stem}-unzipped"))
}

/// Unzips `fmu` into `target/bench/<folder>/` (fresh each run) and returns the folder.
fn unzip_to(fmu: &Path, folder: &str) -> PathBuf {
    let dir = PathBuf::from("target/bench").join(folder);
    let _ = std::fs::remove_dir_all(&dir);
    let file = std::fs::File::open(fmu).unwrap_or_else(|e| fail(format!("{}: {e} (build it with scripts/build-fmu)", fmu.display())));
    let mut archive = zip::ZipArchive::new(file).unwrap_or_else(|e| fail(format!("{}: not a zip archive: {e}", fmu.display())));
    archive.extract(&dir).unwrap_or_else(|e| fail(format!("unzipping {}: {e}", fmu.display())));
    dir
}

fn dlsym<T: Copy>(lib: *mut c_void, name: &str, path: &Path) -> T {
    dlsym_opt(lib, name).unwrap_or_else(|| fail(format!("{}: no symbol {name}", path.display())))
}

/// The symbol `name` as a function pointer of type T, or None if the library lacks it.
fn dlsym_opt<T: Copy>(lib: *mut c_void, name: &str) -> Option<T> {
    let c = CString::new(name).unwrap();
    // SAFETY: lib is a handle from dlopen; the symbol is looked up by its C name.
    let p = unsafe { libc::dlsym(lib, c.as_ptr()) };
    if p.is_null() {
        return None;
    }
    assert_eq!(std::mem::size_of::<T>(), std::mem::size_of::<*mut c_void>());
    // SAFETY: T is the function pointer type of the FMI 2.0 function of that name.
    Some(unsafe { std::mem::transmute_copy(&p) })
}

fn load(path: &Path, model_description: Option<&Path>, label: String) -> Fmu {
    let (so, xml_path, resources) = if path.extension().is_some_and(|e| e == "so") {
        let xml = model_description
            .map(Path::to_path_buf)
            .unwrap_or_else(|| "modelDescription/DynamicStall/modelDescription.xml".into());
        (Some(path.to_path_buf()), xml, None)
    } else {
        let dir = if path.is_dir() { path.to_path_buf() } else { unzip(path) };
        (None, dir.join("modelDescription.xml"), Some(dir.join("resources")))
    };
    let xml = std::fs::read_to_string(&xml_path).unwrap_or_else(|e| fail(format!("{}: {e}", xml_path.display())));
    let (guid, id, vars) = read_model_description(&xml).unwrap_or_else(|e| fail(format!("{}: {e}", xml_path.display())));
    let so = so.unwrap_or_else(|| xml_path.parent().unwrap().join("binaries/linux64").join(format!("{id}.so")));
    let so = std::fs::canonicalize(&so).unwrap_or_else(|e| fail(format!("{}: {e}", so.display())));
    let vr = |name: &str| {
        vars.iter().find(|(n, _)| n == name).map(|&(_, v)| v).unwrap_or_else(|| fail(format!("no variable {name} in {}", xml_path.display())))
    };
    let inputs = ["pitch", "pitch_rate", "pitch_acceleration", "plunge", "plunge_velocity", "plunge_acceleration", "velocity", "velocity_rate"];
    let vrs = Vrs {
        inputs: inputs.map(vr),
        sampled_inputs: ["pitch", "plunge", "velocity"].map(vr),
        outputs: ["CL", "CM", "CD"].map(vr),
        model: vr("model"),
        rates: vr("rates"),
        substeps: vr("substeps"),
    };
    let cpath = CString::new(so.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: dlopen of a path; RTLD_LOCAL keeps two builds' symbols apart.
    let lib = unsafe { libc::dlopen(cpath.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
    if lib.is_null() {
        // SAFETY: dlerror returns a message after a failed dlopen.
        let err = unsafe { CStr::from_ptr(libc::dlerror()) }.to_string_lossy().into_owned();
        fail(format!("dlopen {}: {err}", so.display()));
    }
    let api = Api {
        instantiate: dlsym(lib, "fmi2Instantiate", &so),
        free_instance: dlsym(lib, "fmi2FreeInstance", &so),
        setup_experiment: dlsym(lib, "fmi2SetupExperiment", &so),
        enter_initialization_mode: dlsym(lib, "fmi2EnterInitializationMode", &so),
        exit_initialization_mode: dlsym(lib, "fmi2ExitInitializationMode", &so),
        terminate: dlsym(lib, "fmi2Terminate", &so),
        set_real: dlsym(lib, "fmi2SetReal", &so),
        get_real: dlsym(lib, "fmi2GetReal", &so),
        set_integer: dlsym(lib, "fmi2SetInteger", &so),
        get_integer: dlsym(lib, "fmi2GetInteger", &so),
        do_step: dlsym(lib, "fmi2DoStep", &so),
    };
    let me_api = || {
        Some(MeApi {
            get_fmu_state: dlsym_opt(lib, "fmi2GetFMUstate")?,
            set_fmu_state: dlsym_opt(lib, "fmi2SetFMUstate")?,
            free_fmu_state: dlsym_opt(lib, "fmi2FreeFMUstate")?,
            serialized_fmu_state_size: dlsym_opt(lib, "fmi2SerializedFMUstateSize")?,
            serialize_fmu_state: dlsym_opt(lib, "fmi2SerializeFMUstate")?,
            de_serialize_fmu_state: dlsym_opt(lib, "fmi2DeSerializeFMUstate")?,
            new_discrete_states: dlsym_opt(lib, "fmi2NewDiscreteStates")?,
            enter_continuous_time_mode: dlsym_opt(lib, "fmi2EnterContinuousTimeMode")?,
            set_continuous_states: dlsym_opt(lib, "fmi2SetContinuousStates")?,
            get_derivatives: dlsym_opt(lib, "fmi2GetDerivatives")?,
            get_event_indicators: dlsym_opt(lib, "fmi2GetEventIndicators")?,
            get_directional_derivative: dlsym_opt(lib, "fmi2GetDirectionalDerivative")?,
        })
    };
    let find = |name: &str| vars.iter().find(|(n, _)| n == name).map(|&(_, v)| v);
    let me = if start_tags(&xml, "ModelExchange").is_empty() {
        None
    } else {
        (|| {
            let states: Vec<_> = STATE_NAMES.iter().map(|n| find(n)).collect::<Option<_>>()?;
            let derivatives: Vec<_> = DERIVATIVE_NAMES.iter().map(|n| find(n)).collect::<Option<_>>()?;
            Some(Me { api: me_api()?, states: states.try_into().ok()?, derivatives: derivatives.try_into().ok()? })
        })()
    };
    if me.is_none() {
        eprintln!("bench_cabi: {label}: no Model Exchange (or not its 8 states); the ME and directional-derivative rows are left out");
    }
    let resource_uri = resources.filter(|r| r.is_dir()).and_then(|r| std::fs::canonicalize(r).ok()).map(|r| {
        CString::new(format!("file://{}", r.display())).unwrap()
    });
    eprintln!("bench_cabi: {label}: {}", so.display());
    Fmu { label, api, guid: CString::new(guid).unwrap(), resource_uri, vr: vrs, me }
}

// ------------------------------------------------------------------ the cases

/// Communication step (s): the FMU's default `max_step`, so one RK4 substep per step.
const STEP_S: f64 = 0.00314;
/// Precomputed communication steps, replayed cyclically (about 25 cycles).
const TABLE_LEN: usize = 1024;
/// Speed of sound and semichord of the model description's defaults.
const SPEED_OF_SOUND_MPS: f64 = 330.0;
const SEMICHORD_M: f64 = 0.2;

/// A pitch oscillation θ0 ± Δθ about the quarter chord at reduced frequency k, Mach M.
#[derive(Clone, Copy)]
struct Case {
    name: &'static str,
    mean_deg: f64,
    amplitude_deg: f64,
    reduced_frequency: f64,
    mach: f64,
}

const CASES: [Case; 2] = [
    Case { name: "attached", mean_deg: 5.0, amplitude_deg: 2.0, reduced_frequency: 0.1, mach: 0.3 },
    Case { name: "deep_stall", mean_deg: 15.0, amplitude_deg: 10.0, reduced_frequency: 0.1, mach: 0.3 },
];

/// Model names and `model` enumeration values of the model description.
const MODELS: [(&str, c_int); 3] = [("quasi_steady", 1), ("petot", 2), ("modified", 3)];
const RATES_INPUTS: c_int = 1;
const RATES_DIFFERENTIATE: c_int = 2;

impl Case {
    /// The 8 inputs (pitch, its rates, plunge and its rates, velocity, its rate) at `t`,
    /// `phase` radians into the cycle.
    fn inputs(&self, t: f64, phase: f64) -> [f64; 8] {
        let v = self.mach * SPEED_OF_SOUND_MPS;
        let omega = self.reduced_frequency * v / SEMICHORD_M;
        let (amp, mean) = (self.amplitude_deg.to_radians(), self.mean_deg.to_radians());
        let (s, c) = (omega * t + phase).sin_cos();
        [mean + amp * s, amp * omega * c, -amp * omega * omega * s, 0.0, 0.0, 0.0, v, 0.0]
    }

    fn table(&self, phase: f64) -> Vec<[f64; 8]> {
        (0..TABLE_LEN).map(|k| self.inputs(k as f64 * STEP_S, phase)).collect()
    }
}

fn case_named(name: &str) -> Case {
    *CASES.iter().find(|c| c.name == name).unwrap_or_else(|| fail(format!("unknown case {name} (attached, deep_stall)")))
}

fn model_code(name: &str) -> c_int {
    MODELS.iter().find(|m| m.0 == name).map(|m| m.1).unwrap_or_else(|| fail(format!("unknown model {name}")))
}

// ------------------------------------------------------------------ one instance

/// An instance in StepComplete, stepping through one case.
struct Instance<'a> {
    fmu: &'a Fmu,
    c: fmi2Component,
    time: f64,
    rates: c_int,
}

// SAFETY: FMI 2.0 allows an instance to be used from any thread, one thread at a time;
// each `Instance` is owned by one thread at a time.
unsafe impl Send for Instance<'_> {}

impl<'a> Instance<'a> {
    fn instantiate(fmu: &'a Fmu, name: &CStr) -> fmi2Component {
        Self::instantiate_as(fmu, name, FMI2_CO_SIMULATION)
    }

    fn instantiate_as(fmu: &'a Fmu, name: &CStr, fmu_type: fmi2Type) -> fmi2Component {
        let uri = fmu.resource_uri.as_ref().map_or(std::ptr::null(), |u| u.as_ptr());
        // SAFETY: valid C strings and callbacks that outlive the instance.
        let c = unsafe { (fmu.api.instantiate)(name.as_ptr(), fmu_type, fmu.guid.as_ptr(), uri, &CALLBACKS.0, FMI2_FALSE, FMI2_FALSE) };
        if c.is_null() {
            fail(format!("{}: fmi2Instantiate returned NULL", fmu.label));
        }
        c
    }

    fn new(fmu: &'a Fmu, model: c_int, rates: c_int) -> Self {
        let c = Self::instantiate(fmu, c"bench");
        let api = &fmu.api;
        let check = |what: &str, st: fmi2Status| {
            if st != FMI2_OK {
                fail(format!("{}: {what} returned {st:?}", fmu.label));
            }
        };
        // SAFETY: c is a live instance; the arrays have the lengths passed.
        unsafe {
            check("fmi2SetInteger", (api.set_integer)(c, [fmu.vr.model, fmu.vr.rates].as_ptr(), 2, [model, rates].as_ptr()));
            check("fmi2SetupExperiment", (api.setup_experiment)(c, FMI2_FALSE, 0.0, 0.0, FMI2_FALSE, 0.0));
            check("fmi2EnterInitializationMode", (api.enter_initialization_mode)(c));
            check("fmi2ExitInitializationMode", (api.exit_initialization_mode)(c));
        }
        Instance { fmu, c, time: 0.0, rates }
    }

    /// The number of substeps the last fmi2DoStep took.
    fn substeps(&self) -> c_int {
        let mut n = 0;
        // SAFETY: live instance, one value.
        let st = unsafe { (self.fmu.api.get_integer)(self.c, &self.fmu.vr.substeps, 1, &mut n) };
        if st != FMI2_OK {
            fail(format!("{}: fmi2GetInteger(substeps) returned {st:?}", self.fmu.label));
        }
        n
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        // SAFETY: c is live and freed once.
        unsafe {
            (self.fmu.api.terminate)(self.c);
            (self.fmu.api.free_instance)(self.c);
        }
    }
}

/// What a host does each communication step: set the inputs, step, get CL, CM, CD.
/// `passes` times over `table`. Kept out of line: callgrind collects inside it.
#[inline(never)]
fn cabi_loop(inst: &mut Instance, table: &[[f64; 8]], passes: usize) -> [f64; 3] {
    let api = inst.fmu.api;
    let vr = &inst.fmu.vr;
    let (set_vrs, n_set): (&[fmi2ValueReference], usize) =
        if inst.rates == RATES_INPUTS { (&vr.inputs, 8) } else { (&vr.sampled_inputs, 3) };
    let mut out = [0.0; 3];
    // The statuses OR-ed together as C ints: nonzero when any call did not return fmi2OK.
    let mut status: c_int = FMI2_OK as c_int;
    for _ in 0..passes {
        for values in table {
            // rates=differentiate sets pitch, plunge, velocity: entries 0, 3, 6.
            let sampled = [values[0], values[3], values[6]];
            let v = if n_set == 8 { values.as_ptr() } else { sampled.as_ptr() };
            // SAFETY: live instance; arrays of the lengths passed.
            unsafe {
                status |= (api.set_real)(inst.c, set_vrs.as_ptr(), n_set, v) as c_int;
                status |= (api.do_step)(inst.c, inst.time, STEP_S, FMI2_TRUE) as c_int;
                status |= (api.get_real)(inst.c, vr.outputs.as_ptr(), 3, out.as_mut_ptr()) as c_int;
            }
            inst.time += STEP_S;
        }
    }
    if status != FMI2_OK as c_int {
        fail(format!("{}: a call in the step loop returned status {status} (see the FMU's message above)", inst.fmu.label));
    }
    std::hint::black_box(out)
}

/// The loop callgrind counts (`--toggle-collect='*callgrind_loop*'`): the warm-up
/// before it goes through `cabi_loop` directly and is not counted.
#[inline(never)]
fn callgrind_loop(inst: &mut Instance, table: &[[f64; 8]], passes: usize) -> [f64; 3] {
    cabi_loop(inst, table, passes)
}

// ------------------------------------------------------------------ Model Exchange and directional derivatives

/// Points of a case's trajectory sampled for the directional-derivative rows (one instance
/// each, every `TABLE_LEN / DD_POINTS` = 32 steps: spread over the cycle's phases).
const DD_POINTS: usize = 32;

/// One point of a case's trajectory: the inputs at t_k, the aerodynamic states at t_k
/// (of the Co-Simulation instance stepping through the case) and whether the stall
/// equations are on there (the event indicator z >= 0).
#[derive(Clone, Copy)]
struct Point {
    inputs: [f64; 8],
    states: [f64; 8],
    stalled: bool,
}

/// The instances of the Model Exchange and directional-derivative rows of one model and case.
struct MeSetup<'a> {
    /// Co-Simulation, on the limit cycle: the `cabi_step` timed beside the rows.
    cs: Instance<'a>,
    table: Vec<[f64; 8]>,
    points: Vec<Point>,
    /// Model Exchange on the attached and the stalled branch (each only if a point needs it);
    /// kept alive for `me_comps`, which point into them.
    _me_branch: [Option<Instance<'a>>; 2],
    /// The instance of each point's branch.
    me_comps: Vec<fmi2Component>,
    /// Co-Simulation instances at the `DD_POINTS` points (FMU state copied from `cs`, inputs set).
    dd_cs: Vec<Instance<'a>>,
    /// Model Exchange instances at the same points (branch, inputs and states of the point).
    dd_me: Vec<Instance<'a>>,
}

/// `fail` unless `st` is fmi2OK.
fn check(fmu: &Fmu, what: &str, st: fmi2Status) {
    if st != FMI2_OK {
        fail(format!("{}: {what} returned {st:?}", fmu.label));
    }
}

impl<'a> Instance<'a> {
    /// A Model Exchange instance in Continuous-Time Mode on the branch of `p` (`stalled` is
    /// set from the inputs at fmi2NewDiscreteStates), with the inputs and states of `p`.
    fn new_me(fmu: &'a Fmu, me: &Me, model: c_int, p: &Point) -> Self {
        let c = Self::instantiate_as(fmu, c"bench-me", FMI2_MODEL_EXCHANGE);
        let (api, vr) = (&fmu.api, &fmu.vr);
        // SAFETY: c is a live instance; the arrays have the lengths passed; info is one fmi2EventInfo.
        unsafe {
            let set = [model, RATES_INPUTS];
            check(fmu, "fmi2SetInteger", (api.set_integer)(c, [vr.model, vr.rates].as_ptr(), 2, set.as_ptr()));
            check(fmu, "fmi2SetupExperiment", (api.setup_experiment)(c, FMI2_FALSE, 0.0, 0.0, FMI2_FALSE, 0.0));
            check(fmu, "fmi2EnterInitializationMode", (api.enter_initialization_mode)(c));
            check(fmu, "fmi2SetReal", (api.set_real)(c, vr.inputs.as_ptr(), 8, p.inputs.as_ptr()));
            check(fmu, "fmi2ExitInitializationMode", (api.exit_initialization_mode)(c));
            for _ in 0..10 {
                let mut info = fmi2EventInfo::default();
                check(fmu, "fmi2NewDiscreteStates", (me.api.new_discrete_states)(c, &mut info));
                if info.new_discrete_states_needed == FMI2_FALSE {
                    break;
                }
            }
            check(fmu, "fmi2EnterContinuousTimeMode", (me.api.enter_continuous_time_mode)(c));
            check(fmu, "fmi2SetContinuousStates", (me.api.set_continuous_states)(c, p.states.as_ptr(), 8));
        }
        Instance { fmu, c, time: 0.0, rates: RATES_INPUTS }
    }
}

impl<'a> MeSetup<'a> {
    /// Steps a Co-Simulation instance through `case` (two passes onto the limit cycle, then
    /// one more recording each point) and builds the instances of the rows from it.
    fn new(fmu: &'a Fmu, me: &Me, model: &str, case: Case) -> Self {
        let code = model_code(model);
        let table = case.table(0.0);
        let mut cs = Instance::new(fmu, code, RATES_INPUTS);
        cabi_loop(&mut cs, &table, 2);
        let probe = Instance::new_me(fmu, me, code, &Point { inputs: table[0], states: [0.0; 8], stalled: false });
        let (mut points, mut dd_cs) = (Vec::with_capacity(TABLE_LEN), Vec::new());
        for (k, inputs) in table.iter().enumerate() {
            let (mut states, mut z) = ([0.0; 8], [0.0; 1]);
            // SAFETY: live instances; arrays of the lengths passed.
            unsafe {
                check(fmu, "fmi2GetReal(states)", (fmu.api.get_real)(cs.c, me.states.as_ptr(), 8, states.as_mut_ptr()));
                check(fmu, "fmi2SetReal", (fmu.api.set_real)(probe.c, fmu.vr.inputs.as_ptr(), 8, inputs.as_ptr()));
                check(fmu, "fmi2GetEventIndicators", (me.api.get_event_indicators)(probe.c, z.as_mut_ptr(), 1));
            }
            points.push(Point { inputs: *inputs, states, stalled: z[0] >= 0.0 });
            if k % (TABLE_LEN / DD_POINTS) == 0 {
                let copy = Instance::new(fmu, code, RATES_INPUTS);
                let (mut state, mut size): (fmi2FMUstate, usize) = (std::ptr::null_mut(), 0);
                // SAFETY: live instances; an FMU state belongs to the instance that made it and is
                // freed by it once; the buffer has the size passed.
                unsafe {
                    let m = &me.api;
                    check(fmu, "fmi2GetFMUstate", (m.get_fmu_state)(cs.c, &mut state));
                    check(fmu, "fmi2SerializedFMUstateSize", (m.serialized_fmu_state_size)(cs.c, state, &mut size));
                    let mut bytes = vec![0 as fmi2Byte; size];
                    check(fmu, "fmi2SerializeFMUstate", (m.serialize_fmu_state)(cs.c, state, bytes.as_mut_ptr(), size));
                    check(fmu, "fmi2FreeFMUstate", (m.free_fmu_state)(cs.c, &mut state));
                    check(fmu, "fmi2DeSerializeFMUstate", (m.de_serialize_fmu_state)(copy.c, bytes.as_ptr(), size, &mut state));
                    check(fmu, "fmi2SetFMUstate", (m.set_fmu_state)(copy.c, state));
                    check(fmu, "fmi2FreeFMUstate", (m.free_fmu_state)(copy.c, &mut state));
                    check(fmu, "fmi2SetReal", (fmu.api.set_real)(copy.c, fmu.vr.inputs.as_ptr(), 8, inputs.as_ptr()));
                }
                dd_cs.push(copy);
            }
            cabi_loop(&mut cs, std::slice::from_ref(inputs), 1);
        }
        drop(probe);
        let me_branch: [Option<Instance>; 2] = [false, true]
            .map(|b| points.iter().find(|p| p.stalled == b).map(|p| Instance::new_me(fmu, me, code, p)));
        let me_comps = points.iter().map(|p| me_branch[p.stalled as usize].as_ref().unwrap().c).collect();
        let dd_me =
            points.iter().step_by(TABLE_LEN / DD_POINTS).map(|p| Instance::new_me(fmu, me, code, p)).collect();
        MeSetup { cs, table, points, _me_branch: me_branch, me_comps, dd_cs, dd_me }
    }

    fn stalled_share(&self) -> f64 {
        self.points.iter().filter(|p| p.stalled).count() as f64 / self.points.len() as f64
    }
}

/// What a Model Exchange host does at each right-hand-side evaluation: set the 8 inputs
/// and the 8 states, get the 8 derivatives; `passes` times over the trajectory's points,
/// each on the instance of its branch. Kept out of line (callgrind).
#[inline(never)]
fn me_loop(fmu: &Fmu, me: &Me, comps: &[fmi2Component], points: &[Point], passes: usize) -> [f64; 8] {
    let (api, mapi) = (fmu.api, me.api);
    let inputs = fmu.vr.inputs.as_ptr();
    let mut dx = [0.0; 8];
    let mut status: c_int = FMI2_OK as c_int;
    for _ in 0..passes {
        for (&c, p) in comps.iter().zip(points) {
            // SAFETY: live Model Exchange instances in Continuous-Time Mode; arrays of the lengths passed.
            unsafe {
                status |= (api.set_real)(c, inputs, 8, p.inputs.as_ptr()) as c_int;
                status |= (mapi.set_continuous_states)(c, p.states.as_ptr(), 8) as c_int;
                status |= (mapi.get_derivatives)(c, dx.as_mut_ptr(), 8) as c_int;
            }
        }
    }
    if status != FMI2_OK as c_int {
        fail(format!("{}: a call in the Model Exchange loop returned status {status}", fmu.label));
    }
    std::hint::black_box(dx)
}

/// One fmi2GetDirectionalDerivative per instance (the unknowns w.r.t. one known, seed 1),
/// `passes` times over `comps`. Kept out of line (callgrind).
#[inline(never)]
fn dd_loop(fmu: &Fmu, me: &Me, comps: &[fmi2Component], unknowns: &[fmi2ValueReference], known: fmi2ValueReference, passes: usize) -> [f64; 11] {
    let dd = me.api.get_directional_derivative;
    let mut out = [0.0; 11];
    let n = unknowns.len().min(out.len());
    let seed = [1.0];
    let mut status: c_int = FMI2_OK as c_int;
    for _ in 0..passes {
        for &c in comps {
            // SAFETY: live instances; arrays of the lengths passed (n <= 11 unknowns, one known).
            unsafe {
                status |= dd(c, unknowns.as_ptr(), n, &known, 1, seed.as_ptr(), out.as_mut_ptr()) as c_int;
            }
        }
    }
    if status != FMI2_OK as c_int {
        fail(format!("{}: fmi2GetDirectionalDerivative returned status {status}", fmu.label));
    }
    std::hint::black_box(out)
}

/// The unknowns of the two directional-derivative rows: CS the loads CL, CM, CD; ME the
/// 8 derivatives and CL, CM, CD. The known: pitch.
fn dd_unknowns(fmu: &Fmu, me: &Me) -> (Vec<fmi2ValueReference>, Vec<fmi2ValueReference>, fmi2ValueReference) {
    let cs = fmu.vr.outputs.to_vec();
    let me_col = me.derivatives.iter().chain(&fmu.vr.outputs).copied().collect();
    (cs, me_col, fmu.vr.inputs[0])
}

// The loops callgrind counts with --callgrind-calls (`--toggle-collect='*callgrind_call_*'`).
#[inline(never)]
fn callgrind_call_me_get_derivatives(fmu: &Fmu, me: &Me, s: &MeSetup, passes: usize) -> [f64; 8] {
    me_loop(fmu, me, &s.me_comps, &s.points, passes)
}

// The two directional-derivative wrappers slice their unknowns to different lengths, so that
// the linker cannot fold them into one symbol (identical bodies would be merged).
#[inline(never)]
fn callgrind_call_dd_cs_feedthrough(fmu: &Fmu, me: &Me, comps: &[fmi2Component], unknowns: &[fmi2ValueReference], known: fmi2ValueReference, passes: usize) -> [f64; 11] {
    dd_loop(fmu, me, comps, &unknowns[..3], known, passes)
}

#[inline(never)]
fn callgrind_call_dd_me_column(fmu: &Fmu, me: &Me, comps: &[fmi2Component], unknowns: &[fmi2ValueReference], known: fmi2ValueReference, passes: usize) -> [f64; 11] {
    dd_loop(fmu, me, comps, &unknowns[..11], known, passes)
}

/// --callgrind-calls: the three loops, `calls` calls each (rounded up to whole passes).
fn callgrind_calls(o: &Options, fmu: &Fmu, calls: usize) {
    let me = fmu.me.as_ref().unwrap_or_else(|| fail(format!("{}: no Model Exchange to count", fmu.label)));
    let s = MeSetup::new(fmu, me, &o.model, case_named(&o.case));
    let (cs_u, me_u, known) = dd_unknowns(fmu, me);
    let cs_comps: Vec<fmi2Component> = s.dd_cs.iter().map(|i| i.c).collect();
    let me_comps: Vec<fmi2Component> = s.dd_me.iter().map(|i| i.c).collect();
    // Once each outside the collection (first-call costs: lazy binding, caches).
    me_loop(fmu, me, &s.me_comps, &s.points, 1);
    dd_loop(fmu, me, &cs_comps, &cs_u, known, 1);
    dd_loop(fmu, me, &me_comps, &me_u, known, 1);
    let (p_me, p_dd) = (calls.div_ceil(TABLE_LEN), calls.div_ceil(DD_POINTS));
    let a = callgrind_call_me_get_derivatives(fmu, me, &s, p_me);
    let b = callgrind_call_dd_cs_feedthrough(fmu, me, &cs_comps, &cs_u, known, p_dd);
    let c = callgrind_call_dd_me_column(fmu, me, &me_comps, &me_u, known, p_dd);
    println!("{}: {} {} ({:.0} % of the points stalled)", fmu.label, o.model, o.case, 100.0 * s.stalled_share());
    println!("calls me_get_derivatives {}: last derivatives {a:?}", p_me * TABLE_LEN);
    println!("calls dd_cs_feedthrough {}: last d(CL, CM, CD)/d pitch {:?}", p_dd * DD_POINTS, &b[..3]);
    println!("calls dd_me_column {}: last d(derivatives, CL, CM, CD)/d pitch {c:?}", p_dd * DD_POINTS);
}

/// ns per Model Exchange evaluation (set 8 inputs + set 8 states + get 8 derivatives) and per
/// fmi2GetDirectionalDerivative call (CS: CL, CM, CD w.r.t. pitch; ME: the 8 derivatives and
/// CL, CM, CD w.r.t. pitch), each model and case, with `cabi_step` timed in the same repeats
/// (samples interleaved) and the ratio of each to it per repeat.
fn bench_me(o: &Options, fmus: &[Fmu], rows: &mut Vec<Row>) {
    for fmu in fmus {
        let Some(me) = fmu.me.as_ref() else { continue };
        let (cs_u, me_u, known) = dd_unknowns(fmu, me);
        for case in CASES {
            for (model, _) in MODELS {
                let mut s = MeSetup::new(fmu, me, model, case);
                let cs_comps: Vec<fmi2Component> = s.dd_cs.iter().map(|i| i.c).collect();
                let me_comps: Vec<fmi2Component> = s.dd_me.iter().map(|i| i.c).collect();
                let p_step = calibrate(o.sample, |p| {
                    cabi_loop(&mut s.cs, &s.table, p);
                });
                let p_me = calibrate(o.sample, |p| {
                    me_loop(fmu, me, &s.me_comps, &s.points, p);
                });
                let p_dcs = calibrate(o.sample, |p| {
                    dd_loop(fmu, me, &cs_comps, &cs_u, known, p);
                });
                let p_dme = calibrate(o.sample, |p| {
                    dd_loop(fmu, me, &me_comps, &me_u, known, p);
                });
                let mut samples = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
                for _ in 0..o.repeats {
                    let t = thread_cpu_s();
                    cabi_loop(&mut s.cs, &s.table, p_step);
                    samples[0].push((thread_cpu_s() - t) * 1e9 / (p_step * TABLE_LEN) as f64);
                    let t = thread_cpu_s();
                    me_loop(fmu, me, &s.me_comps, &s.points, p_me);
                    samples[1].push((thread_cpu_s() - t) * 1e9 / (p_me * TABLE_LEN) as f64);
                    let t = thread_cpu_s();
                    dd_loop(fmu, me, &cs_comps, &cs_u, known, p_dcs);
                    samples[2].push((thread_cpu_s() - t) * 1e9 / (p_dcs * DD_POINTS) as f64);
                    let t = thread_cpu_s();
                    dd_loop(fmu, me, &me_comps, &me_u, known, p_dme);
                    samples[3].push((thread_cpu_s() - t) * 1e9 / (p_dme * DD_POINTS) as f64);
                }
                let stalled = format!("{:.0} % of the points stalled", 100.0 * s.stalled_share());
                let [step, me_s, dcs, dme] = samples;
                let ratio = |x: &[f64]| x.iter().zip(&step).map(|(a, b)| a / b).collect::<Vec<f64>>();
                let row = |name: &str, unit: &'static str, per: &'static str, samples: Vec<f64>, note: String| Row {
                    name: name.into(),
                    model: model.into(),
                    case: case.name.into(),
                    fmu: fmu.label.clone(),
                    unit,
                    per,
                    samples,
                    note,
                };
                let me_what = format!(
                    "ME: fmi2SetReal(8 inputs) + fmi2SetContinuousStates(8) + fmi2GetDerivatives(8), inputs and states of the \
                     CS trajectory ({} points, each on its event branch; {stalled})",
                    TABLE_LEN
                );
                let dcs_what = format!(
                    "CS: one fmi2GetDirectionalDerivative, d(CL, CM, CD)/d pitch at {DD_POINTS} points of the trajectory"
                );
                let dme_what = format!(
                    "ME: one fmi2GetDirectionalDerivative, d(8 derivatives, CL, CM, CD)/d pitch at {DD_POINTS} points of the trajectory"
                );
                let vs = "per repeat, over cabi_step timed in the same repeat (samples interleaved)";
                rows.push(row("ratio_me_get_derivatives", "x", "cabi_step", ratio(&me_s), format!("me_get_derivatives / cabi_step, {vs}")));
                rows.push(row("ratio_dd_cs_feedthrough", "x", "cabi_step", ratio(&dcs), format!("dd_cs_feedthrough / cabi_step, {vs}")));
                rows.push(row("ratio_dd_me_column", "x", "cabi_step", ratio(&dme), format!("dd_me_column / cabi_step, {vs}")));
                rows.push(row("me_get_derivatives", "ns", "call", me_s, me_what));
                rows.push(row("dd_cs_feedthrough", "ns", "call", dcs, dcs_what));
                rows.push(row("dd_me_column", "ns", "call", dme, dme_what));
                rows.push(row("cabi_step_beside_me", "ns", "step", step, "cabi_step timed interleaved with the three rows above".into()));
            }
        }
    }
}

// ------------------------------------------------------------------ FMI 3.0 arrays (issue 13)
//
// The FMI 3 archive (target/fmu/fmi3/DynamicStall.fmu) holds the same shared library; a blade
// of N stations is one instance with `stations` = N (configuration mode). Per step the host
// makes 3 calls whatever N: fmi3SetFloat64 of the 8 inputs of every station, fmi3DoStep,
// fmi3GetFloat64 of CL, CM, CD of every station. The function types are those of the FMI 3.0
// header fmi3FunctionTypes.h (fmi3Boolean = C bool, fmi3Status = C int enum).

type Fmi3Instance = *mut c_void;
type Fmi3Status = c_int;
type Fmi3Vr = u32;
const FMI3_OK: Fmi3Status = 0;
/// fmi3LogMessageCallback.
type Fmi3Log = unsafe extern "C" fn(*mut c_void, Fmi3Status, *const std::os::raw::c_char, *const std::os::raw::c_char);

/// Prints what the FMU logs (only warnings and errors: logging is off).
unsafe extern "C" fn logger3(_env: *mut c_void, status: Fmi3Status, category: *const std::os::raw::c_char, message: *const std::os::raw::c_char) {
    // SAFETY: the FMU passes NUL-terminated strings (or null) that live during the call.
    let text = |p: *const std::os::raw::c_char| if p.is_null() { "".into() } else { unsafe { CStr::from_ptr(p) }.to_string_lossy() };
    eprintln!("bench_cabi: FMI 3 FMU [{}] status {status}: {}", text(category), text(message));
}

/// The fmi3 functions the benchmark calls (fmi3FunctionTypes.h: fmi3InstantiateCoSimulationTYPE, …).
#[derive(Clone, Copy)]
struct Api3 {
    instantiate: unsafe extern "C" fn(
        *const std::os::raw::c_char,
        *const std::os::raw::c_char,
        *const std::os::raw::c_char,
        bool,
        bool,
        bool,
        bool,
        *const Fmi3Vr,
        usize,
        *mut c_void,
        Option<Fmi3Log>,
        *const c_void,
    ) -> Fmi3Instance,
    free_instance: unsafe extern "C" fn(Fmi3Instance),
    enter_configuration_mode: unsafe extern "C" fn(Fmi3Instance) -> Fmi3Status,
    exit_configuration_mode: unsafe extern "C" fn(Fmi3Instance) -> Fmi3Status,
    enter_initialization_mode: unsafe extern "C" fn(Fmi3Instance, bool, f64, f64, bool, f64) -> Fmi3Status,
    exit_initialization_mode: unsafe extern "C" fn(Fmi3Instance) -> Fmi3Status,
    terminate: unsafe extern "C" fn(Fmi3Instance) -> Fmi3Status,
    set_float64: unsafe extern "C" fn(Fmi3Instance, *const Fmi3Vr, usize, *const f64, usize) -> Fmi3Status,
    get_float64: unsafe extern "C" fn(Fmi3Instance, *const Fmi3Vr, usize, *mut f64, usize) -> Fmi3Status,
    get_int32: unsafe extern "C" fn(Fmi3Instance, *const Fmi3Vr, usize, *mut i32, usize) -> Fmi3Status,
    set_int64: unsafe extern "C" fn(Fmi3Instance, *const Fmi3Vr, usize, *const i64, usize) -> Fmi3Status,
    set_uint64: unsafe extern "C" fn(Fmi3Instance, *const Fmi3Vr, usize, *const u64, usize) -> Fmi3Status,
    do_step: unsafe extern "C" fn(Fmi3Instance, f64, f64, bool, *mut bool, *mut bool, *mut bool, *mut f64) -> Fmi3Status,
}

/// The loaded FMI 3 archive: its functions, token, resource path and value references.
struct Fmu3 {
    api: Api3,
    token: CString,
    resource_path: Option<CString>,
    vr: Vrs,
    stations: Fmi3Vr,
}

/// instantiationToken, CoSimulation model identifier and (name, value reference) of every
/// variable of an FMI 3.0 model description (any type element).
fn read_model_description3(xml: &str) -> Result<(String, String, Variables), String> {
    let root = start_tags(xml, "fmiModelDescription").into_iter().next().ok_or("no <fmiModelDescription>")?;
    if attribute(root, "fmiVersion") != Some("3.0") {
        return Err("not an FMI 3.0 model description (fmiVersion)".into());
    }
    let token = attribute(root, "instantiationToken").ok_or("no instantiationToken attribute")?.to_string();
    let cs = start_tags(xml, "CoSimulation").into_iter().next().ok_or("no <CoSimulation>")?;
    let id = attribute(cs, "modelIdentifier").ok_or("no modelIdentifier")?.to_string();
    let mut vars = Vec::new();
    for element in ["Float64", "Float32", "Int32", "Int64", "UInt64", "Boolean", "String", "Enumeration"] {
        for tag in start_tags(xml, element) {
            if let (Some(name), Some(vr)) = (attribute(tag, "name"), attribute(tag, "valueReference").and_then(|v| v.parse().ok())) {
                vars.push((name.to_string(), vr));
            }
        }
    }
    Ok((token, id, vars))
}

/// Loads an FMI 3 archive (.fmu, unzipped under `target/bench/fmi3-<stem>-unzipped`) or folder.
fn load3(path: &Path) -> Fmu3 {
    let dir = if path.is_dir() {
        path.to_path_buf()
    } else {
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "fmu".into());
        unzip_to(path, &format!("fmi3-{stem}-unzipped"))
    };
    let xml_path = dir.join("modelDescription.xml");
    let xml = std::fs::read_to_string(&xml_path).unwrap_or_else(|e| fail(format!("{}: {e}", xml_path.display())));
    let (token, id, vars) = read_model_description3(&xml).unwrap_or_else(|e| fail(format!("{}: {e}", xml_path.display())));
    let so = dir.join("binaries/x86_64-linux").join(format!("{id}.so"));
    let so = std::fs::canonicalize(&so).unwrap_or_else(|e| fail(format!("{}: {e}", so.display())));
    let vr = |name: &str| {
        vars.iter().find(|(n, _)| n == name).map(|&(_, v)| v).unwrap_or_else(|| fail(format!("no variable {name} in {}", xml_path.display())))
    };
    let inputs = ["pitch", "pitch_rate", "pitch_acceleration", "plunge", "plunge_velocity", "plunge_acceleration", "velocity", "velocity_rate"];
    let vrs = Vrs {
        inputs: inputs.map(vr),
        sampled_inputs: ["pitch", "plunge", "velocity"].map(vr),
        outputs: ["CL", "CM", "CD"].map(vr),
        model: vr("model"),
        rates: vr("rates"),
        substeps: vr("substeps"),
    };
    let cpath = CString::new(so.as_os_str().as_encoded_bytes()).unwrap();
    // SAFETY: dlopen of a path; RTLD_LOCAL keeps it apart from the FMI 2 archive's copy.
    let lib = unsafe { libc::dlopen(cpath.as_ptr(), libc::RTLD_NOW | libc::RTLD_LOCAL) };
    if lib.is_null() {
        // SAFETY: dlerror returns a message after a failed dlopen.
        let err = unsafe { CStr::from_ptr(libc::dlerror()) }.to_string_lossy().into_owned();
        fail(format!("dlopen {}: {err}", so.display()));
    }
    let api = Api3 {
        instantiate: dlsym(lib, "fmi3InstantiateCoSimulation", &so),
        free_instance: dlsym(lib, "fmi3FreeInstance", &so),
        enter_configuration_mode: dlsym(lib, "fmi3EnterConfigurationMode", &so),
        exit_configuration_mode: dlsym(lib, "fmi3ExitConfigurationMode", &so),
        enter_initialization_mode: dlsym(lib, "fmi3EnterInitializationMode", &so),
        exit_initialization_mode: dlsym(lib, "fmi3ExitInitializationMode", &so),
        terminate: dlsym(lib, "fmi3Terminate", &so),
        set_float64: dlsym(lib, "fmi3SetFloat64", &so),
        get_float64: dlsym(lib, "fmi3GetFloat64", &so),
        get_int32: dlsym(lib, "fmi3GetInt32", &so),
        set_int64: dlsym(lib, "fmi3SetInt64", &so),
        set_uint64: dlsym(lib, "fmi3SetUInt64", &so),
        do_step: dlsym(lib, "fmi3DoStep", &so),
    };
    let resources = dir.join("resources");
    let resource_path = resources.is_dir().then(|| std::fs::canonicalize(&resources).ok()).flatten().map(|r| {
        CString::new(format!("{}/", r.display())).unwrap()
    });
    eprintln!("bench_cabi: FMI 3: {}", so.display());
    Fmu3 { api, token: CString::new(token).unwrap(), resource_path, vr: vrs, stations: vr("stations") }
}

/// The stations counts of the FMI 3 rows.
const BLADE_STATIONS: [usize; 4] = [1, 8, 32, 128];

/// A blade: one FMI 3 instance with `n` stations in Step Mode, rates = inputs. Station s
/// follows the case `offset[s]` steps ahead in its input table (the stations are at
/// different phases of the cycle, some stalled, some not).
struct Blade<'a> {
    fmu: &'a Fmu3,
    i: Fmi3Instance,
    n: usize,
    time: f64,
    offsets: Vec<usize>,
    /// The inputs of every station, variable-major (pitch[0..n], pitch_rate[0..n], …).
    values: Vec<f64>,
    out: Vec<f64>,
    /// Host C calls made in the step loop.
    calls: u64,
}

impl<'a> Blade<'a> {
    fn new(fmu: &'a Fmu3, n: usize, model: c_int) -> Self {
        let api = &fmu.api;
        let res = fmu.resource_path.as_ref().map_or(std::ptr::null(), |r| r.as_ptr());
        // SAFETY: valid C strings; no required intermediate variables; a logger that outlives the instance.
        let i = unsafe {
            (api.instantiate)(c"bench".as_ptr(), fmu.token.as_ptr(), res, false, false, false, false, std::ptr::null(), 0, std::ptr::null_mut(), Some(logger3), std::ptr::null())
        };
        if i.is_null() {
            fail("fmi3InstantiateCoSimulation returned NULL");
        }
        let check = |what: &str, st: Fmi3Status| {
            if st != FMI3_OK {
                fail(format!("FMI 3: {what} returned {st}"));
            }
        };
        // SAFETY: i is a live instance; the arrays have the lengths passed.
        unsafe {
            check("fmi3EnterConfigurationMode", (api.enter_configuration_mode)(i));
            check("fmi3SetUInt64(stations)", (api.set_uint64)(i, &fmu.stations, 1, &(n as u64), 1));
            check("fmi3ExitConfigurationMode", (api.exit_configuration_mode)(i));
            check("fmi3SetInt64(model, rates)", (api.set_int64)(i, [fmu.vr.model, fmu.vr.rates].as_ptr(), 2, [model as i64, RATES_INPUTS as i64].as_ptr(), 2));
            check("fmi3EnterInitializationMode", (api.enter_initialization_mode)(i, false, 0.0, 0.0, false, 0.0));
            check("fmi3ExitInitializationMode", (api.exit_initialization_mode)(i));
        }
        let offsets = (0..n).map(|s| (s * 37) % TABLE_LEN).collect();
        Blade { fmu, i, n, time: 0.0, offsets, values: vec![0.0; 8 * n], out: vec![0.0; 3 * n], calls: 0 }
    }

    /// The most substeps any station took in the last fmi3DoStep.
    fn substeps(&self) -> i32 {
        let mut n = vec![0i32; self.n];
        // SAFETY: live instance; `n` has one value per station.
        let st = unsafe { (self.fmu.api.get_int32)(self.i, &self.fmu.vr.substeps, 1, n.as_mut_ptr(), self.n) };
        if st != FMI3_OK {
            fail(format!("FMI 3: fmi3GetInt32(substeps) returned {st}"));
        }
        n.into_iter().max().unwrap_or(0)
    }
}

impl Drop for Blade<'_> {
    fn drop(&mut self) {
        // SAFETY: i is live and freed once.
        unsafe {
            (self.fmu.api.terminate)(self.i);
            (self.fmu.api.free_instance)(self.i);
        }
    }
}

/// What a blade host does each communication step: write every station's 8 inputs into one
/// array, fmi3SetFloat64 of it, fmi3DoStep, fmi3GetFloat64 of every station's CL, CM, CD.
/// Steps `steps` times from step `from` of the table. Out of line: callgrind collects in it.
#[inline(never)]
fn fmi3_loop(b: &mut Blade, table: &[[f64; 8]], from: usize, steps: usize) -> f64 {
    let api = b.fmu.api;
    let vr = b.fmu.vr;
    let n = b.n;
    let mut status: c_int = FMI3_OK;
    let (mut event, mut terminate, mut early, mut last) = (false, false, false, 0.0);
    for k in from..from + steps {
        for (s, &off) in b.offsets.iter().enumerate() {
            let row = &table[(k + off) % table.len()];
            for (j, x) in row.iter().enumerate() {
                b.values[j * n + s] = *x;
            }
        }
        // SAFETY: live instance; arrays of the lengths passed (8 and 3 variables of n elements).
        unsafe {
            status |= (api.set_float64)(b.i, vr.inputs.as_ptr(), 8, b.values.as_ptr(), 8 * n);
            status |= (api.do_step)(b.i, b.time, STEP_S, true, &mut event, &mut terminate, &mut early, &mut last);
            status |= (api.get_float64)(b.i, vr.outputs.as_ptr(), 3, b.out.as_mut_ptr(), 3 * n);
        }
        b.calls += 3;
        b.time += STEP_S;
    }
    if status != FMI3_OK || event || terminate || early {
        fail(format!("FMI 3, {n} stations: a call in the step loop returned status {status} (event {event}, terminate {terminate}, early return {early})"));
    }
    std::hint::black_box(b.out[0])
}

/// The loop callgrind counts with --callgrind-fmi3 (`--toggle-collect='*callgrind_fmi3_loop*'`).
#[inline(never)]
fn callgrind_fmi3_loop(b: &mut Blade, table: &[[f64; 8]], steps: usize) -> f64 {
    fmi3_loop(b, table, 0, steps)
}

/// Steps of a blade sample: about `TABLE_LEN` station-steps per pass, at least 8 steps.
fn blade_pass(n: usize) -> usize {
    (TABLE_LEN / n).max(8)
}

/// ns per station-step through the FMI 3 C ABI at 1, 8, 32 and 128 stations (modified, deep
/// stall, rates = inputs, one substep per step), with the FMI 2 single-station cabi_step timed
/// in the same repeats (samples interleaved), the ratio per repeat, and the host's C calls per step.
fn bench_fmi3(o: &Options, fmu: &Fmu, fmu3: &Fmu3, rows: &mut Vec<Row>) {
    let (model, case) = ("modified", case_named("deep_stall"));
    let table = case.table(0.0);
    let mut single = Instance::new(fmu, model_code(model), RATES_INPUTS);
    cabi_loop(&mut single, &table, 2);
    let mut blades: Vec<Blade> = BLADE_STATIONS.iter().map(|&n| Blade::new(fmu3, n, model_code(model))).collect();
    let mut substeps = Vec::new();
    for b in blades.iter_mut() {
        fmi3_loop(b, &table, 0, 2 * TABLE_LEN); // onto the limit cycle
        let mut most = 0;
        for k in 0..64 {
            fmi3_loop(b, &table, k, 1);
            most = most.max(b.substeps());
        }
        substeps.push(most);
        b.calls = 0;
    }
    let p_single = calibrate(o.sample, |p| {
        cabi_loop(&mut single, &table, p);
    });
    let passes: Vec<usize> = blades
        .iter_mut()
        .map(|b| {
            let steps = blade_pass(b.n);
            calibrate(o.sample, |p| {
                fmi3_loop(b, &table, 0, p * steps);
            })
        })
        .collect();
    let mut fmi2 = Vec::new();
    let mut per_station = vec![Vec::new(); blades.len()];
    let mut calls = vec![Vec::new(); blades.len()];
    let mut ratio = vec![Vec::new(); blades.len()];
    for _ in 0..o.repeats {
        let t = thread_cpu_s();
        cabi_loop(&mut single, &table, p_single);
        let step2 = (thread_cpu_s() - t) * 1e9 / (p_single * TABLE_LEN) as f64;
        fmi2.push(step2);
        for (k, b) in blades.iter_mut().enumerate() {
            let steps = passes[k] * blade_pass(b.n);
            let (c0, t) = (b.calls, thread_cpu_s());
            fmi3_loop(b, &table, 0, steps);
            let ns = (thread_cpu_s() - t) * 1e9 / (steps * b.n) as f64;
            per_station[k].push(ns);
            calls[k].push((b.calls - c0) as f64 / steps as f64);
            ratio[k].push(ns / step2);
        }
    }
    let row = |name: &str, case: String, unit: &'static str, per: &'static str, samples: Vec<f64>, note: String| Row {
        name: name.into(),
        model: model.into(),
        case,
        fmu: "fmi3".into(),
        unit,
        per,
        samples,
        note,
    };
    for (k, &n) in BLADE_STATIONS.iter().enumerate() {
        let c = format!("deep_stall N={n}");
        let what = format!(
            "fmi3SetFloat64(8 inputs × {n}) + fmi3DoStep + fmi3GetFloat64(CL, CM, CD × {n}) / {n} stations; \
             substeps per step: {}",
            substeps[k]
        );
        let blade: Vec<f64> = per_station[k].iter().map(|x| x * n as f64).collect();
        rows.push(row("fmi3_station_step", c.clone(), "ns", "station-step", per_station[k].clone(), what));
        rows.push(row("fmi3_blade_step", c.clone(), "ns", "step", blade, format!("the whole blade of {n} stations, one step")));
        rows.push(row(
            "ratio_fmi3_station_step",
            c.clone(),
            "x",
            "cabi_step",
            ratio[k].clone(),
            "fmi3_station_step / the FMI 2 cabi_step timed in the same repeat (samples interleaved)".into(),
        ));
        rows.push(row("fmi3_calls_per_step", c, "calls", "step", calls[k].clone(), "host C calls per blade step, counted in the loop".into()));
    }
    rows.push(Row {
        name: "cabi_step_beside_fmi3".into(),
        model: model.into(),
        case: case.name.into(),
        fmu: fmu.label.clone(),
        unit: "ns",
        per: "step",
        samples: fmi2,
        note: "FMI 2 cabi_step (one station) timed interleaved with the fmi3_station_step rows".into(),
    });
}

// ------------------------------------------------------------------ measurement

/// Times the FMU's C ABI as a host sees it: dlopen of the packaged shared library, then
/// ns per fmi2SetReal + fmi2DoStep + fmi2GetReal (communication step 0.00314 s, one RK4
/// substep), ns per instantiate + free, bytes per live instance, and the parallel speed-up.
/// Per-call times are thread CPU time (the machine is shared), the speed-up wall time.
/// With --callgrind-steps only the stepping loop runs (`callgrind_loop`, for valgrind
/// --tool=callgrind --collect-atstart=no --toggle-collect='*callgrind_loop*').
#[derive(Parser, Debug)]
#[command(name = "bench_cabi", version)]
struct Cli {
    /// A .fmu (unzipped under target/bench/), an unzipped FMU folder, or a .so (with --model-description); repeat to compare builds side by side (samples interleaved) [default: target/fmu/DynamicStall.fmu]
    #[arg(long, value_name = "PATH")]
    fmu: Vec<PathBuf>,
    /// The model description of a --fmu given as .so [default: modelDescription/DynamicStall/modelDescription.xml]
    #[arg(long, value_name = "XML")]
    model_description: Option<PathBuf>,
    /// Samples per benchmark (>= 1) [default: 21; 3 with --quick]
    #[arg(long, value_name = "N", value_parser = count, allow_negative_numbers = true)]
    repeats: Option<usize>,
    /// Thread CPU time per sample, ms (>= 1) [default: 20; 5 with --quick]
    #[arg(long, value_name = "MS", value_parser = count, allow_negative_numbers = true)]
    sample_ms: Option<usize>,
    /// Instances alive in the memory benchmark (>= 1) [default: 10000; 1000 with --quick]
    #[arg(long, value_name = "N", value_parser = count, allow_negative_numbers = true)]
    instances: Option<usize>,
    /// Instances of the parallel benchmark (>= 1) [default: 1000, also with --quick]
    #[arg(long, value_name = "N", value_parser = count, allow_negative_numbers = true)]
    parallel_instances: Option<usize>,
    /// Steps of each instance in the parallel benchmark (>= 1) [default: 200; 20 with --quick]
    #[arg(long, value_name = "N", value_parser = count, allow_negative_numbers = true)]
    parallel_steps: Option<usize>,
    /// A short pass of everything (checks that it all runs; the numbers are rough): the --quick defaults above
    #[arg(long)]
    quick: bool,
    /// Write the results as JSON to FILE [default: none]
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Run only the stepping loop for this many steps (>= 1; rounded up to whole passes of 1024 steps), for callgrind
    #[arg(long, value_name = "N", value_parser = count, allow_negative_numbers = true)]
    callgrind_steps: Option<usize>,
    /// Run only the Model Exchange and directional-derivative loops for this many calls each (>= 1; rounded up to whole passes), for callgrind (--toggle-collect='*callgrind_call_*')
    #[arg(long, value_name = "N", value_parser = count, allow_negative_numbers = true, conflicts_with = "callgrind_steps")]
    callgrind_calls: Option<usize>,
    /// The FMI 3 archive (or its unzipped folder) of the fmi3_* rows; left out when it does not exist [default: target/fmu/fmi3/DynamicStall.fmu]
    #[arg(long, value_name = "PATH")]
    fmi3: Option<PathBuf>,
    /// Run only the FMI 3 blade loop (modified, deep stall) for this many steps (>= 1) with --stations stations, for callgrind (--toggle-collect='*callgrind_fmi3_loop*')
    #[arg(long, value_name = "N", value_parser = count, allow_negative_numbers = true, conflicts_with_all = ["callgrind_steps", "callgrind_calls"])]
    callgrind_fmi3: Option<usize>,
    /// Only the fmi3_* rows and the FMI 2 cabi_step beside them
    #[arg(long)]
    fmi3_only: bool,
    /// With --callgrind-fmi3: the number of stations of the blade (>= 1)
    #[arg(long, value_name = "N", value_parser = count, allow_negative_numbers = true, default_value_t = 1)]
    stations: usize,
    /// With --callgrind-steps or --callgrind-calls: the aerodynamic model
    #[arg(long, value_enum, default_value_t = ModelName::Modified)]
    model: ModelName,
    /// With --callgrind-steps or --callgrind-calls: the case (attached: 5 ± 2 deg; deep_stall: 15 ± 10 deg; k = 0.1, M = 0.3)
    #[arg(long, value_enum, default_value_t = CaseName::DeepStall)]
    case: CaseName,
    /// With --callgrind-steps: the rates as inputs (8 inputs set) or differentiated (3 inputs set)
    #[arg(long, value_enum, default_value_t = RatesName::Inputs)]
    rates: RatesName,
}

/// The names of `CASES`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum CaseName {
    #[value(name = "attached")]
    Attached,
    #[value(name = "deep_stall")]
    DeepStall,
}

impl CaseName {
    fn as_str(self) -> &'static str {
        match self {
            CaseName::Attached => "attached",
            CaseName::DeepStall => "deep_stall",
        }
    }
}

/// The settings of a run: the command line with the defaults (full or quick) filled in.
struct Options {
    fmus: Vec<PathBuf>,
    model_description: Option<PathBuf>,
    repeats: usize,
    sample: Duration,
    quick: bool,
    json: Option<PathBuf>,
    callgrind_steps: Option<usize>,
    callgrind_calls: Option<usize>,
    fmi3: PathBuf,
    callgrind_fmi3: Option<usize>,
    fmi3_only: bool,
    stations: usize,
    model: String,
    case: String,
    rates: c_int,
    instances: usize,
    parallel_instances: usize,
    parallel_steps: usize,
}

impl Options {
    fn new(cli: Cli) -> Self {
        // (full, quick) defaults.
        let pick = |given: Option<usize>, full: usize, quick: usize| given.unwrap_or(if cli.quick { quick } else { full });
        let mut fmus = cli.fmu.clone();
        if fmus.is_empty() {
            fmus.push("target/fmu/DynamicStall.fmu".into());
        }
        Options {
            fmus,
            model_description: cli.model_description.clone(),
            repeats: pick(cli.repeats, 21, QUICK_REPEATS),
            sample: Duration::from_millis(pick(cli.sample_ms, 20, QUICK_SAMPLE_MS) as u64),
            quick: cli.quick,
            json: cli.json.clone(),
            callgrind_steps: cli.callgrind_steps,
            callgrind_calls: cli.callgrind_calls,
            fmi3: cli.fmi3.clone().unwrap_or_else(|| "target/fmu/fmi3/DynamicStall.fmu".into()),
            callgrind_fmi3: cli.callgrind_fmi3,
            fmi3_only: cli.fmi3_only,
            stations: cli.stations,
            model: cli.model.as_str().into(),
            case: cli.case.as_str().into(),
            rates: match cli.rates {
                RatesName::Inputs => RATES_INPUTS,
                RatesName::Differentiate => RATES_DIFFERENTIATE,
            },
            instances: pick(cli.instances, 10_000, QUICK_INSTANCES),
            parallel_instances: pick(cli.parallel_instances, 1_000, QUICK_PARALLEL_INSTANCES),
            parallel_steps: pick(cli.parallel_steps, 200, QUICK_PARALLEL_STEPS),
        }
    }
}

/// The --quick settings (a pass of everything well inside scripts/bench --quick's budget).
const QUICK_REPEATS: usize = 3;
const QUICK_SAMPLE_MS: usize = 5;
const QUICK_INSTANCES: usize = 1_000;
const QUICK_PARALLEL_INSTANCES: usize = 1_000; // as in full mode
const QUICK_PARALLEL_STEPS: usize = 20;

/// One row of results: samples of `unit` per `per`.
struct Row {
    name: String,
    model: String,
    case: String,
    fmu: String,
    unit: &'static str,
    per: &'static str,
    samples: Vec<f64>,
    note: String,
}

fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// CPU time of the calling thread (s): unlike the wall clock it leaves out the time
/// the thread waits while other tenants of this shared machine run. Step, lifecycle
/// and calibration timings use it; the parallel speed-up uses the wall clock.
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// How many passes of `op` fill one sample.
fn calibrate(sample: Duration, mut op: impl FnMut(usize)) -> usize {
    op(1);
    let t = thread_cpu_s();
    op(1);
    let one = (thread_cpu_s() - t).max(1e-9);
    ((sample.as_secs_f64() / one).ceil() as usize).max(1)
}

/// ns per communication step of each model and case, every FMU's samples interleaved.
fn bench_steps(o: &Options, fmus: &[Fmu], rows: &mut Vec<Row>) {
    let mut variants: Vec<(&str, Case, c_int)> = Vec::new();
    for case in CASES {
        for (model, _) in MODELS {
            variants.push((model, case, RATES_INPUTS));
        }
    }
    variants.push(("modified", case_named("deep_stall"), RATES_DIFFERENTIATE));
    for (model, case, rates) in variants {
        let table = case.table(0.0);
        let mut insts: Vec<Instance> = fmus.iter().map(|f| Instance::new(f, model_code(model), rates)).collect();
        // Onto the limit cycle; check the substeps (one per step is the benchmark's premise).
        let mut substeps = Vec::new();
        for inst in insts.iter_mut() {
            cabi_loop(inst, &table, 2);
            let mut n = 0;
            for values in table.iter().take(64) {
                cabi_loop(inst, std::slice::from_ref(values), 1);
                n = n.max(inst.substeps());
            }
            substeps.push(n);
        }
        let passes: Vec<usize> =
            insts.iter_mut().map(|inst| calibrate(o.sample, |p| {
                cabi_loop(inst, &table, p);
            })).collect();
        let mut samples = vec![Vec::new(); insts.len()];
        for _ in 0..o.repeats {
            for (k, inst) in insts.iter_mut().enumerate() {
                let t = thread_cpu_s();
                cabi_loop(inst, &table, passes[k]);
                samples[k].push((thread_cpu_s() - t) * 1e9 / (passes[k] * TABLE_LEN) as f64);
            }
        }
        for (k, s) in samples.into_iter().enumerate() {
            let name = if rates == RATES_INPUTS { "cabi_step" } else { "cabi_step_differentiate" };
            let inputs = if rates == RATES_INPUTS { 8 } else { 3 };
            rows.push(Row {
                name: name.into(),
                model: model.into(),
                case: case.name.into(),
                fmu: fmus[k].label.clone(),
                unit: "ns",
                per: "step",
                samples: s,
                note: format!("fmi2SetReal({inputs}) + fmi2DoStep + fmi2GetReal(3); substeps per step: {}", substeps[k]),
            });
        }
    }
}

/// ns per fmi2Instantiate + fmi2FreeInstance, and with initialization in between.
fn bench_lifecycle(o: &Options, fmu: &Fmu, rows: &mut Vec<Row>) {
    let pairs = |n: usize| {
        for _ in 0..n {
            let c = Instance::instantiate(fmu, c"bench");
            // SAFETY: c is live and freed once.
            unsafe { (fmu.api.free_instance)(c) };
        }
    };
    let passes = calibrate(o.sample, pairs);
    let samples = (0..o.repeats)
        .map(|_| {
            let t = thread_cpu_s();
            pairs(passes);
            (thread_cpu_s() - t) * 1e9 / passes as f64
        })
        .collect();
    rows.push(Row {
        name: "instantiate_free".into(),
        model: "modified".into(),
        case: "-".into(),
        fmu: fmu.label.clone(),
        unit: "ns",
        per: "instance",
        samples,
        note: "fmi2Instantiate + fmi2FreeInstance".into(),
    });
    let full = |n: usize| {
        for _ in 0..n {
            drop(Instance::new(fmu, 3, RATES_INPUTS));
        }
    };
    let passes = calibrate(o.sample, full);
    let samples = (0..o.repeats)
        .map(|_| {
            let t = thread_cpu_s();
            full(passes);
            (thread_cpu_s() - t) * 1e9 / passes as f64
        })
        .collect();
    rows.push(Row {
        name: "instantiate_init_free".into(),
        model: "modified".into(),
        case: "-".into(),
        fmu: fmu.label.clone(),
        unit: "ns",
        per: "instance",
        samples,
        note: "fmi2Instantiate, SetInteger(2), SetupExperiment, Enter/ExitInitializationMode, Terminate, FreeInstance".into(),
    });
}

/// Bytes the process's malloc has handed out and not taken back (the FMU's Rust
/// allocator is the system malloc, so this counts the FMU's heap, which a counting
/// allocator in this harness would not see).
fn heap_in_use() -> f64 {
    // SAFETY: glibc's mallinfo2 has no preconditions.
    let m = unsafe { libc::mallinfo2() };
    (m.uordblks + m.hblkhd) as f64
}

/// Resident set size from /proc/self/statm (bytes).
fn resident() -> f64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    let pages: f64 = statm.split_whitespace().nth(1).and_then(|p| p.parse().ok()).unwrap_or(f64::NAN);
    // SAFETY: sysconf has no preconditions.
    pages * unsafe { libc::sysconf(libc::_SC_PAGESIZE) } as f64
}

/// Memory per live instance with `o.instances` alive: heap (mallinfo2) right after
/// instantiation and after initialization and one step; RSS on the first round only
/// (later rounds reuse the pages the first one freed).
fn bench_memory(o: &Options, fmu: &Fmu, rows: &mut Vec<Row>) {
    let n = o.instances;
    let rounds = 5.min(o.repeats.max(1));
    let (mut heap_new, mut heap_stepped, mut rss_new) = (Vec::new(), Vec::new(), Vec::new());
    let inputs = case_named("deep_stall").inputs(0.0, 0.0);
    for round in 0..rounds {
        let mut all: Vec<fmi2Component> = Vec::with_capacity(n);
        let (h_vec, r_vec) = (heap_in_use(), resident());
        for _ in 0..n {
            all.push(Instance::instantiate(fmu, c"bench"));
        }
        heap_new.push((heap_in_use() - h_vec) / n as f64);
        if round == 0 {
            rss_new.push((resident() - r_vec) / n as f64);
        }
        for &c in &all {
            // SAFETY: live instances; arrays of the lengths passed.
            unsafe {
                let api = &fmu.api;
                (api.setup_experiment)(c, FMI2_FALSE, 0.0, 0.0, FMI2_FALSE, 0.0);
                (api.enter_initialization_mode)(c);
                (api.exit_initialization_mode)(c);
                (api.set_real)(c, fmu.vr.inputs.as_ptr(), 8, inputs.as_ptr());
                if (api.do_step)(c, 0.0, STEP_S, FMI2_TRUE) != FMI2_OK {
                    fail("fmi2DoStep failed in the memory benchmark");
                }
            }
        }
        heap_stepped.push((heap_in_use() - h_vec) / n as f64);
        for c in all {
            // SAFETY: live, freed once.
            unsafe { (fmu.api.free_instance)(c) };
        }
    }
    let row = |name: &str, samples: Vec<f64>, note: String| Row {
        name: name.into(),
        model: "modified".into(),
        case: "-".into(),
        fmu: fmu.label.clone(),
        unit: "bytes",
        per: "instance",
        samples,
        note,
    };
    rows.push(row("heap_per_instance", heap_new, format!("mallinfo2, {n} instances alive, after fmi2Instantiate")));
    rows.push(row(
        "heap_per_instance_stepped",
        heap_stepped,
        format!("mallinfo2, {n} instances alive, after initialization and one fmi2DoStep"),
    ));
    rows.push(row("rss_per_instance", rss_new, format!("/proc/self/statm, {n} instances alive, first round")));
}

/// 1,000 instances (modified, deep stall, phases spread over the cycle) stepped on one
/// thread, then on one thread per core (instances split among them): time per
/// instance-step and the speed-up; the results must be bit-identical.
fn bench_parallel(o: &Options, fmu: &Fmu, rows: &mut Vec<Row>) {
    let n = o.parallel_instances;
    let threads = std::thread::available_parallelism().map(|p| p.get()).unwrap_or(1);
    let case = case_named("deep_stall");
    let tables: Vec<Vec<[f64; 8]>> = (0..n)
        .map(|i| (0..o.parallel_steps).map(|k| case.inputs(k as f64 * STEP_S, i as f64 * 0.001)).collect())
        .collect();
    // Each worker's outputs and the CPU time it spent stepping.
    let run = |insts: &mut [Instance], tables: &[Vec<[f64; 8]>]| -> (Vec<[f64; 3]>, f64) {
        let mut last = vec![[0.0; 3]; insts.len()];
        let cpu = thread_cpu_s();
        for k in 0..o.parallel_steps {
            for ((inst, table), out) in insts.iter_mut().zip(tables).zip(last.iter_mut()) {
                *out = cabi_loop(inst, &table[k..k + 1], 1);
            }
        }
        (last, thread_cpu_s() - cpu)
    };
    let (mut seq, mut par, mut seq_cpu, mut par_cpu) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let repeats = o.repeats.clamp(1, 7);
    for _ in 0..repeats {
        let mut insts: Vec<Instance> = (0..n).map(|_| Instance::new(fmu, 3, RATES_INPUTS)).collect();
        let t = Instant::now();
        let (a, cpu) = run(&mut insts, &tables);
        seq.push(t.elapsed().as_secs_f64() * 1e9 / (n * o.parallel_steps) as f64);
        seq_cpu.push(cpu * 1e9 / (n * o.parallel_steps) as f64);
        drop(insts);

        let mut insts: Vec<Instance> = (0..n).map(|_| Instance::new(fmu, 3, RATES_INPUTS)).collect();
        let chunk = n.div_ceil(threads);
        let t = Instant::now();
        let (b, cpu): (Vec<[f64; 3]>, f64) = std::thread::scope(|s| {
            let handles: Vec<_> = insts
                .chunks_mut(chunk)
                .zip(tables.chunks(chunk))
                .map(|(insts, tables)| s.spawn(|| run(insts, tables)))
                .collect();
            let mut all = Vec::with_capacity(n);
            let mut cpu = 0.0;
            for h in handles {
                let (outs, c) = h.join().unwrap();
                all.extend(outs);
                cpu += c;
            }
            (all, cpu)
        });
        par.push(t.elapsed().as_secs_f64() * 1e9 / (n * o.parallel_steps) as f64);
        par_cpu.push(cpu * 1e9 / (n * o.parallel_steps) as f64);
        let same = a.iter().flatten().zip(b.iter().flatten()).all(|(x, y)| x.to_bits() == y.to_bits());
        if !same {
            fail("parallel results differ from sequential ones");
        }
    }
    let speedup: Vec<f64> = seq.iter().zip(&par).map(|(s, p)| s / p).collect();
    let row = |name: &str, unit: &'static str, per: &'static str, samples: Vec<f64>, note: String| Row {
        name: name.into(),
        model: "modified".into(),
        case: "deep_stall".into(),
        fmu: fmu.label.clone(),
        unit,
        per,
        samples,
        note,
    };
    let what = format!("{n} instances × {} steps", o.parallel_steps);
    rows.push(row("parallel_sequential", "ns", "instance-step", seq, format!("{what}, 1 thread")));
    rows.push(row("parallel_threads", "ns", "instance-step", par, format!("{what}, {threads} threads")));
    rows.push(row("parallel_speedup", "x", "run", speedup, format!("{threads} threads vs 1 (wall); results bit-identical")));
    rows.push(row("parallel_cpu_sequential", "ns", "instance-step", seq_cpu, format!("{what}, 1 thread, thread CPU time")));
    rows.push(row(
        "parallel_cpu_threads",
        "ns",
        "instance-step",
        par_cpu,
        format!("{what}, {threads} threads, CPU time summed over threads: equal to the sequential figure means no contention"),
    ));
}

fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for ch in s.chars() {
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => out.push_str(&format!("\\u{:04x}", c as u32)),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn write_json(path: &Path, rows: &[Row], o: &Options) {
    let body: Vec<String> = rows
        .iter()
        .map(|r| {
            let samples: Vec<String> = r.samples.iter().map(|x| format!("{x:.3}")).collect();
            format!(
                "    {{\"suite\": \"cabi\", \"name\": {}, \"model\": {}, \"case\": {}, \"fmu\": {}, \"unit\": {}, \"per\": {}, \
                 \"note\": {}, \"samples\": [{}]}}",
                json_string(&r.name),
                json_string(&r.model),
                json_string(&r.case),
                json_string(&r.fmu),
                json_string(r.unit),
                json_string(r.per),
                json_string(&r.note),
                samples.join(", ")
            )
        })
        .collect();
    let text = format!(
        "{{\n  \"suite\": \"cabi\",\n  \"quick\": {},\n  \"step_s\": {STEP_S},\n  \"sample_ms\": {},\n  \"repeats\": {},\n  \"results\": [\n{}\n  ]\n}}\n",
        o.quick,
        o.sample.as_millis(),
        o.repeats,
        body.join(",\n")
    );
    std::fs::write(path, text).unwrap_or_else(|e| fail(format!("writing {}: {e}", path.display())));
}

fn main() {
    let o = Options::new(cli::parse());
    if let Some(steps) = o.callgrind_fmi3 {
        let fmu3 = load3(&o.fmi3);
        let table = case_named("deep_stall").table(0.0);
        let mut b = Blade::new(&fmu3, o.stations, model_code("modified"));
        fmi3_loop(&mut b, &table, 0, 2 * TABLE_LEN); // onto the limit cycle, outside the collection
        b.calls = 0;
        let out = callgrind_fmi3_loop(&mut b, &table, steps);
        println!("fmi3: {} stations: {steps} steps of modified deep_stall, {} host calls: CL[0] = {out}", o.stations, b.calls);
        return;
    }
    let labels: Vec<String> = if o.fmus.len() == 1 {
        vec!["fmu".into()]
    } else {
        o.fmus.iter().enumerate().map(|(i, p)| format!("{i}:{}", p.display())).collect()
    };
    let fmus: Vec<Fmu> =
        o.fmus.iter().zip(labels).map(|(p, l)| load(p, o.model_description.as_deref(), l)).collect();

    if let Some(steps) = o.callgrind_steps {
        let table = case_named(&o.case).table(0.0);
        for fmu in &fmus {
            let mut inst = Instance::new(fmu, model_code(&o.model), o.rates);
            cabi_loop(&mut inst, &table, 2); // onto the limit cycle, outside the collection
            let passes = steps.div_ceil(TABLE_LEN);
            let out = callgrind_loop(&mut inst, &table, passes);
            println!("{}: {} steps of {} {}: CL CM CD = {out:?}", fmu.label, passes * TABLE_LEN, o.model, o.case);
        }
        return;
    }

    if let Some(calls) = o.callgrind_calls {
        for fmu in &fmus {
            callgrind_calls(&o, fmu, calls);
        }
        return;
    }

    let mut rows = Vec::new();
    if !o.fmi3_only {
        bench_steps(&o, &fmus, &mut rows);
        bench_me(&o, &fmus, &mut rows);
    }
    if o.fmi3.exists() {
        let fmu3 = load3(&o.fmi3);
        bench_fmi3(&o, &fmus[0], &fmu3, &mut rows);
    } else {
        eprintln!("bench_cabi: {} not found: the fmi3_* rows are left out (scripts/build-fmu builds it)", o.fmi3.display());
    }
    if !o.fmi3_only {
        bench_lifecycle(&o, &fmus[0], &mut rows);
        bench_memory(&o, &fmus[0], &mut rows);
        bench_parallel(&o, &fmus[0], &mut rows);
    }

    println!("{:<26} {:<13} {:<11} {:>11} {:>23}  unit", "benchmark", "model", "case", "median", "min–max");
    for r in &rows {
        let (lo, hi) = r.samples.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| (l.min(x), h.max(x)));
        let fmu = if fmus.len() > 1 { format!(" [{}]", r.fmu) } else { String::new() };
        println!(
            "{:<26} {:<13} {:<11} {:>11.1} {:>11.1}–{:<11.1} {}/{}{fmu}",
            r.name,
            r.model,
            r.case,
            median(&r.samples),
            lo,
            hi,
            r.unit,
            r.per
        );
    }
    if let Some(path) = &o.json {
        write_json(path, &rows, &o);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Truth: the model description of this repository, as the packager copies it.
    #[test]
    fn reads_the_repository_model_description() {
        let xml = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../modelDescription/DynamicStall/modelDescription.xml")).unwrap();
        let (guid, id, vars) = read_model_description(&xml).unwrap();
        assert!(guid.starts_with('{') && guid.ends_with('}'), "{guid}");
        assert_eq!(id, "DynamicStall");
        let vr = |n: &str| vars.iter().find(|v| v.0 == n).map(|v| v.1);
        assert_eq!(vr("pitch"), Some(1));
        assert_eq!(vr("CL"), Some(10));
        assert_eq!(vr("substeps"), Some(300));
    }

    /// Truth: a hand-written FMI 3.0 description (FMI 3.0 §2.4: instantiationToken, typed
    /// variable elements); an FMI 2.0 one is refused.
    #[test]
    fn reads_an_fmi3_model_description() {
        let xml = r#"<fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="{t}">
            <CoSimulation modelIdentifier="DS"/><ModelVariables>
            <Float64 name="pitch" valueReference="1"><Dimension valueReference="700"/></Float64>
            <UInt64 name="stations" valueReference="700" causality="structuralParameter"/>
            <Enumeration name="model" valueReference="400" declaredType="ModelKind"/>
            </ModelVariables></fmiModelDescription>"#;
        let (token, id, vars) = read_model_description3(xml).unwrap();
        assert_eq!((token.as_str(), id.as_str()), ("{t}", "DS"));
        let vr = |n: &str| vars.iter().find(|v| v.0 == n).map(|v| v.1);
        assert_eq!((vr("pitch"), vr("stations"), vr("model")), (Some(1), Some(700), Some(400)));
        assert!(read_model_description3(&xml.replace("3.0", "2.0")).is_err());
    }

    /// Truth: hand-written tags; an element whose name only starts the same is not matched.
    #[test]
    fn start_tags_and_attributes() {
        let xml = r#"<a><ScalarVariableX name="no"/><ScalarVariable name="x" valueReference="7"><Real/></ScalarVariable></a>"#;
        let tags = start_tags(xml, "ScalarVariable");
        assert_eq!(tags.len(), 1);
        assert_eq!(attribute(tags[0], "name"), Some("x"));
        assert_eq!(attribute(tags[0], "valueReference"), Some("7"));
        assert_eq!(attribute(tags[0], "causality"), None);
    }
}
