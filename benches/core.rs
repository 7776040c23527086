//! Benchmarks of the safe Rust core (no FMI layer): ns per RK4 substep of each model,
//! attached and in deep stall, plus the pieces of a communication step around it.
//! `rk4_substep` is `ode::rk4_step` over `AeroConfig::derivatives` (the model set up at
//! each of the 4 stages, nothing memoized); `rk4_substep_frozen` is what `slave.rs` does at
//! one substep per step (3 set-ups, Mach-only terms memoized); `rk4_substep_chained` is what
//! it does at 8 substeps per step (each starts from the last one's end: 2 set-ups + 1/8).
//! Times are thread CPU time (the machine is shared).
//!
//! Own harness (`harness = false`), not criterion: criterion and its ~40 dependencies
//! would be compiled on every CI run (`cargo test --all-targets` builds benches), and
//! on this shared 2-core machine what we need is a median and a min–max over repeated
//! samples, written as JSON for `scripts/bench`; that is 100 lines, not a dependency.
//!
//!   cargo bench --bench core                          all cases, 21 samples each
//!   cargo bench --bench core -- --json out.json --repeats 31 --sample-ms 20
//!   cargo bench --bench core -- modified/deep_stall    only the combinations containing that
//!   cargo test --bench core                           one short smoke pass (what CI runs)
//!
//! Motion: pitch about the quarter chord θ(t) = θ0 + Δθ sin ωt with ω = 2kV/c, no plunge,
//! V = M·a (a = 330 m/s, NACA 0012 defaults; `deep_stall_pulsating`: V = M·a (1 + 0.2 sin ωt),
//! so that the Mach number differs at every instant), communication step 0.00314 s with one
//! RK4 substep per step, as the FMU takes it at the default `max_step`. Each
//! communication step's motion polynomial (`StepMotion`) is precomputed for 1024 steps
//! (about 25 cycles) and replayed cyclically; the states run on through the cycles, so
//! every substep depends on the last one, as in a simulation.

use dynamic_stall::aero::mach_cache::MachCache;
use dynamic_stall::aero::{AeroConfig, AeroState, ModelKind, Motion};
use dynamic_stall::kinematics::StepMotion;
use dynamic_stall::model::{Environment, Model, NoLog};
use dynamic_stall::ode::{rk4_step, rk4_step_frozen};
use dynamic_stall::models::dynamic_stall::DynamicStall;
use dynamic_stall::variables::dynamic_stall::idx;
use std::hint::black_box;
use std::time::Duration;

/// Communication step of the benchmark cases (s): the FMU's default `max_step`.
const STEP_S: f64 = 0.00314;
/// Number of precomputed communication steps replayed cyclically.
const TABLE_LEN: usize = 1024;

/// A pitch oscillation θ0 ± Δθ at reduced frequency k and Mach number M.
#[derive(Clone, Copy)]
struct Case {
    name: &'static str,
    mean_deg: f64,
    amplitude_deg: f64,
    reduced_frequency: f64,
    mach: f64,
    /// Pulsating flow: V = V0 (1 + λ sin ωt), in phase with the pitch (0: steady flow).
    velocity_amplitude: f64,
}

const CASES: [Case; 3] = [
    Case { name: "attached", mean_deg: 5.0, amplitude_deg: 2.0, reduced_frequency: 0.1, mach: 0.3, velocity_amplitude: 0.0 },
    Case { name: "deep_stall", mean_deg: 15.0, amplitude_deg: 10.0, reduced_frequency: 0.1, mach: 0.3, velocity_amplitude: 0.0 },
    // Deep stall in pulsating flow (a rotor section in forward flight): the Mach number
    // changes at every instant, so the per-Mach memo never hits.
    Case {
        name: "deep_stall_pulsating",
        mean_deg: 15.0,
        amplitude_deg: 10.0,
        reduced_frequency: 0.1,
        mach: 0.3,
        velocity_amplitude: 0.2,
    },
];

const MODELS: [(&str, ModelKind, i32); 3] = [
    ("quasi_steady", ModelKind::QuasiSteady, idx::MODEL_QUASI_STEADY),
    ("petot", ModelKind::Petot, idx::MODEL_PETOT),
    ("modified", ModelKind::Modified, idx::MODEL_MODIFIED),
];

impl Case {
    /// The motion at time `t` with its exact rates.
    fn motion(&self, config: &AeroConfig, t: f64) -> Motion {
        let v = self.mach * config.speed_of_sound_mps;
        let omega = self.reduced_frequency * v / config.semichord_m;
        let (amp, mean) = (self.amplitude_deg.to_radians(), self.mean_deg.to_radians());
        let (s, c) = (omega * t).sin_cos();
        let lambda = self.velocity_amplitude;
        Motion {
            pitch_rad: mean + amp * s,
            pitch_rate_radps: amp * omega * c,
            pitch_acc_radps2: -amp * omega * omega * s,
            velocity_mps: v * (1.0 + lambda * s),
            velocity_rate_mps2: v * lambda * omega * c,
            ..Motion::default()
        }
    }

    /// The motion polynomials of `TABLE_LEN` consecutive communication steps.
    fn table(&self, config: &AeroConfig) -> Vec<StepMotion> {
        (0..TABLE_LEN).map(|k| StepMotion::from_inputs(&self.motion(config, k as f64 * STEP_S))).collect()
    }
}

/// The integration the FMU does in one communication step at one substep.
#[inline(never)]
fn substeps(config: &AeroConfig, table: &[StepMotion], passes: usize, mut x: AeroState) -> AeroState {
    for _ in 0..passes {
        for sm in table {
            let mut f = |s: f64, y: &AeroState| config.derivatives(&sm.at(s), y);
            x = rk4_step(&mut f, 0.0, &x, STEP_S);
        }
    }
    x
}

/// The same substeps as the FMU takes them at one substep per communication step: the
/// model set up once at each of RK4's three distinct times (`AeroConfig::at_motion_cached`,
/// `ode::rk4_step_frozen`), not four, its Mach-only terms memoized in a `MachCache`.
#[inline(never)]
fn frozen_substeps(
    config: &AeroConfig,
    cache: &mut MachCache,
    table: &[StepMotion],
    passes: usize,
    mut x: AeroState,
) -> AeroState {
    for _ in 0..passes {
        for sm in table {
            let start = config.at_motion_cached(&sm.at(0.0), cache);
            let mid = config.at_motion_cached(&sm.at(0.5 * STEP_S), cache);
            let end = config.at_motion_cached(&sm.at(STEP_S), cache);
            x = rk4_step_frozen(|y| start.derivatives(y), |y| mid.derivatives(y), |y| end.derivatives(y), &x, STEP_S);
        }
    }
    x
}

/// Substeps inside a communication step, as the FMU takes them when a step needs more
/// than one (a long step, or the stability bound): each of the `CHAINED` substeps of a
/// step starts from the model at the previous substep's end, so a substep sets the model
/// up twice (midpoint, end), plus once per communication step for its start.
#[inline(never)]
fn chained_substeps(
    config: &AeroConfig,
    cache: &mut MachCache,
    table: &[StepMotion],
    passes: usize,
    mut x: AeroState,
) -> AeroState {
    let dt = STEP_S / CHAINED as f64;
    for _ in 0..passes {
        for sm in table {
            let mut start = config.at_motion_cached(&sm.at(0.0), cache);
            for k in 0..CHAINED {
                let s0 = k as f64 * dt;
                let mid = config.at_motion_cached(&sm.at(s0 + 0.5 * dt), cache);
                let end = config.at_motion_cached(&sm.at(s0 + dt), cache);
                x = rk4_step_frozen(|y| start.derivatives(y), |y| mid.derivatives(y), |y| end.derivatives(y), &x, dt);
                start = end;
            }
        }
    }
    x
}

/// Substeps per communication step in `chained_substeps`.
const CHAINED: usize = 8;

/// The states after a few cycles from rest, so that timing starts on the limit cycle.
fn settled(config: &AeroConfig, table: &[StepMotion]) -> AeroState {
    substeps(config, table, 2, AeroState::zeros())
}

/// One timed quantity: samples of ns per operation.
struct Measurement {
    name: &'static str,
    model: &'static str,
    case: &'static str,
    per: &'static str,
    samples: Vec<f64>,
}

fn median(xs: &[f64]) -> f64 {
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

struct Options {
    repeats: usize,
    sample: Duration,
    json: Option<String>,
    /// true under `cargo test`: one tiny sample of each, to prove the benches run.
    smoke: bool,
    /// Only the model/case combinations whose "model/case" contains one of these.
    filters: Vec<String>,
}

impl Options {
    fn parse() -> Options {
        let mut o =
            Options { repeats: 21, sample: Duration::from_millis(20), json: None, smoke: true, filters: Vec::new() };
        let mut args = std::env::args().skip(1);
        while let Some(a) = args.next() {
            let mut value = |what: &str| args.next().unwrap_or_else(|| panic!("{a} needs {what}"));
            match a.as_str() {
                // cargo bench passes --bench; cargo test passes nothing.
                "--bench" => o.smoke = false,
                "--repeats" => o.repeats = value("a count").parse().expect("--repeats N"),
                "--sample-ms" => o.sample = Duration::from_millis(value("ms").parse().expect("--sample-ms MS")),
                "--json" => o.json = Some(value("a path")),
                f if !f.starts_with('-') => o.filters.push(f.to_string()),
                _ => {} // cargo's own flags
            }
        }
        if o.smoke {
            o.repeats = 1;
            o.sample = Duration::from_micros(1);
        }
        o
    }
}

/// CPU time of the calling thread (s): unlike the wall clock it leaves out the time
/// the thread waits while other tenants of this shared machine run.
fn thread_cpu_s() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Times `op(passes)` (which does `passes × per_pass` operations) in samples of about
/// `opts.sample` of thread CPU time each; returns ns per operation of each sample.
fn time(opts: &Options, per_pass: usize, mut op: impl FnMut(usize)) -> Vec<f64> {
    // Calibrate: how many passes fill one sample.
    op(1);
    let t0 = thread_cpu_s();
    op(1);
    let one = (thread_cpu_s() - t0).max(1e-9);
    let passes = ((opts.sample.as_secs_f64() / one).ceil() as usize).max(1);
    (0..opts.repeats)
        .map(|_| {
            let t = thread_cpu_s();
            op(passes);
            (thread_cpu_s() - t) * 1e9 / (passes * per_pass) as f64
        })
        .collect()
}

/// A DynamicStall instance through its safe `Model` interface, initialized for `case`.
fn model_instance(model_code: i32) -> DynamicStall {
    let mut m = DynamicStall::new();
    m.set_integer(idx::MODEL, model_code);
    m.set_integer(idx::RATES, idx::RATES_INPUTS);
    m.enter_initialization(0.0, &Environment::default(), &mut NoLog).expect("enter initialization");
    m.exit_initialization(&mut NoLog).expect("exit initialization");
    m
}

const INPUTS: [usize; 8] = [
    idx::PITCH,
    idx::PITCH_RATE,
    idx::PITCH_ACCELERATION,
    idx::PLUNGE,
    idx::PLUNGE_VELOCITY,
    idx::PLUNGE_ACCELERATION,
    idx::VELOCITY,
    idx::VELOCITY_RATE,
];

fn input_values(m: &Motion) -> [f64; 8] {
    m.to_array()
}

fn main() {
    let opts = Options::parse();
    let mut results: Vec<Measurement> = Vec::new();
    for case in CASES {
        for (model_name, kind, code) in MODELS {
            let key = format!("{model_name}/{}", case.name);
            if !opts.filters.is_empty() && !opts.filters.iter().any(|f| key.contains(f.as_str())) {
                continue;
            }
            let config = AeroConfig { model: kind, ..AeroConfig::default() };
            let table = case.table(&config);
            let motions: Vec<Motion> = table.iter().map(|sm| sm.at(0.0)).collect();
            let mut push = |name, per, samples| {
                results.push(Measurement { name, model: model_name, case: case.name, per, samples })
            };

            // The headline: one RK4 substep = 4 evaluations of the derivatives.
            let mut x = settled(&config, &table);
            let samples = time(&opts, TABLE_LEN, |passes| {
                x = substeps(black_box(&config), black_box(&table), passes, x);
                black_box(&x);
            });
            push("rk4_substep", "substep", samples);
            let mut x = settled(&config, &table);
            let mut cache = MachCache::new();
            let samples = time(&opts, TABLE_LEN, |passes| {
                x = frozen_substeps(black_box(&config), &mut cache, black_box(&table), passes, x);
                black_box(&x);
            });
            push("rk4_substep_frozen", "substep", samples);
            let mut x = settled(&config, &table);
            let samples = time(&opts, TABLE_LEN * CHAINED, |passes| {
                x = chained_substeps(black_box(&config), &mut cache, black_box(&table), passes, x);
                black_box(&x);
            });
            push("rk4_substep_chained", "substep", samples);

            // Its pieces and the other core calls of a communication step, at states on
            // the limit cycle (each call independent of the last: throughput, not latency).
            let states: Vec<AeroState> = {
                let mut x = settled(&config, &table);
                table
                    .iter()
                    .map(|sm| {
                        let mut f = |s: f64, y: &AeroState| config.derivatives(&sm.at(s), y);
                        x = rk4_step(&mut f, 0.0, &x, STEP_S);
                        x
                    })
                    .collect()
            };
            let c = &config;
            push(
                "derivatives",
                "call",
                time(&opts, TABLE_LEN, |passes| {
                    for _ in 0..passes {
                        for (m, x) in motions.iter().zip(&states) {
                            black_box(black_box(c).derivatives(m, x));
                        }
                    }
                }),
            );
            push(
                "loads",
                "call",
                time(&opts, TABLE_LEN, |passes| {
                    for _ in 0..passes {
                        for (m, x) in motions.iter().zip(&states) {
                            black_box(black_box(c).loads(m, x));
                        }
                    }
                }),
            );
            push(
                "fastest_rate_per_s",
                "call",
                time(&opts, TABLE_LEN, |passes| {
                    for _ in 0..passes {
                        for (m, x) in motions.iter().zip(&states) {
                            black_box(black_box(c).fastest_rate_per_s(m, x));
                        }
                    }
                }),
            );
            push(
                "check_motion",
                "call",
                time(&opts, TABLE_LEN, |passes| {
                    for _ in 0..passes {
                        for m in &motions {
                            let _ = black_box(black_box(c).check_motion(m));
                        }
                    }
                }),
            );

            // The whole model step without the FMI layer: set 8 inputs, do_step, get 3 outputs.
            let mut inst = model_instance(code);
            let values: Vec<[f64; 8]> = motions.iter().map(input_values).collect();
            let mut t = 0.0;
            let step_all = |passes: usize, inst: &mut DynamicStall, t: &mut f64| {
                for _ in 0..passes {
                    for v in &values {
                        for (&i, &x) in INPUTS.iter().zip(v) {
                            inst.set_real(i, x);
                        }
                        inst.do_step(*t, STEP_S, &mut NoLog).expect("do_step");
                        *t += STEP_S;
                        for i in [idx::CL, idx::CM, idx::CD] {
                            black_box(inst.get_real(i).expect("get_real"));
                        }
                    }
                }
            };
            step_all(2, &mut inst, &mut t);
            push("model_step", "step", time(&opts, TABLE_LEN, |passes| step_all(passes, &mut inst, &mut t)));
        }
    }

    println!("{:<20} {:<13} {:<11} {:>11} {:>21}", "benchmark", "model", "case", "median ns", "min–max ns");
    for r in &results {
        let (lo, hi) = r.samples.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        println!(
            "{:<20} {:<13} {:<11} {:>11.1} {:>10.1}–{:<10.1} per {}",
            r.name,
            r.model,
            r.case,
            median(&r.samples),
            lo,
            hi,
            r.per
        );
    }
    if opts.smoke {
        println!("core benchmarks: smoke pass done (run `cargo bench --bench core` to measure)");
    }
    if let Some(path) = &opts.json {
        std::fs::write(path, to_json(&results, &opts)).unwrap_or_else(|e| panic!("writing {path}: {e}"));
    }
}

fn to_json(results: &[Measurement], opts: &Options) -> String {
    let rows: Vec<String> = results
        .iter()
        .map(|r| {
            let samples: Vec<String> = r.samples.iter().map(|x| format!("{x:.3}")).collect();
            format!(
                "    {{\"suite\": \"core\", \"name\": \"{}\", \"model\": \"{}\", \"case\": \"{}\", \"unit\": \"ns\", \
                 \"per\": \"{}\", \"samples\": [{}]}}",
                r.name,
                r.model,
                r.case,
                r.per,
                samples.join(", ")
            )
        })
        .collect();
    format!(
        "{{\n  \"suite\": \"core\",\n  \"step_s\": {STEP_S},\n  \"sample_ms\": {},\n  \"results\": [\n{}\n  ]\n}}\n",
        opts.sample.as_millis(),
        rows.join(",\n")
    )
}
