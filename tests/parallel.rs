//! Scale: 1,000 instances stepped in parallel, one thread per core with the instances
//! split among them, give results bit-identical to the same 1,000 stepped on one thread.
//!
//! Truth: the sequential run. Instances share no mutable state, so neither the thread an
//! instance runs on nor the interleaving of the others may change a single bit. The
//! speed-up is measured by `scripts/bench` (bench_cabi), never asserted here.

mod host;

use host::*;
use dynamic_stall::fmi2::exports::{fmi2DoStep, fmi2GetReal, fmi2SetReal};
use dynamic_stall::fmi2::types::fmi2Status::fmi2OK;

const INSTANCES: usize = 1000;
const STEPS: usize = 120;
const STEP_S: f64 = 0.00314;
const VELOCITY_MPS: f64 = 99.0;

/// What instance `i` simulates: model, rate mode, mean and amplitude of pitch (deg),
/// reduced frequency, phase — all different, so that a mix-up between instances shows.
struct Case {
    model: i32,
    rates: i32,
    mean_deg: f64,
    amplitude_deg: f64,
    omega_radps: f64,
    phase_rad: f64,
}

fn case(i: usize) -> Case {
    let deep = (i / 3) % 2 == 1;
    Case {
        model: 1 + (i % 3) as i32,
        rates: 1 + ((i / 6) % 2) as i32,
        mean_deg: if deep { 15.0 } else { 5.0 },
        amplitude_deg: if deep { 10.0 } else { 2.0 },
        omega_radps: (0.05 + 0.1 * (i % 7) as f64 / 6.0) * VELOCITY_MPS / 0.2,
        phase_rad: i as f64 * 0.0137,
    }
}

/// One live instance and the bits of CL, CM, CD after each of its steps.
struct Running {
    fmu: Host,
    case: Case,
    time: f64,
    bits: Vec<[u64; 3]>,
}

impl Running {
    fn new(i: usize) -> Self {
        let case = case(i);
        let fmu = Host::dynamic_stall_initialized(&[], &[("model", case.model), ("rates", case.rates)]);
        Running { fmu, case, time: 0.0, bits: Vec::with_capacity(STEPS) }
    }

    fn step(&mut self) {
        let c = &self.case;
        let (a, m, w) = (c.amplitude_deg.to_radians(), c.mean_deg.to_radians(), c.omega_radps);
        let (s, co) = (w * self.time + c.phase_rad).sin_cos();
        let u = [m + a * s, a * w * co, -a * w * w * s, 0.0, 0.0, 0.0, VELOCITY_MPS, 0.0];
        let (vrs, values): (Vec<u32>, Vec<f64>) = if c.rates == 1 {
            (INPUTS.map(vr).to_vec(), u.to_vec())
        } else {
            (["pitch", "plunge", "velocity"].map(vr).to_vec(), vec![u[0], u[3], u[6]])
        };
        // SAFETY: the component is live; `vrs` and `values` have the same length, passed.
        let st = unsafe { fmi2SetReal(self.fmu.c(), vrs.as_ptr(), vrs.len(), values.as_ptr()) };
        assert_eq!(st, fmi2OK);
        // SAFETY: the component is live; no pointer argument.
        let st = unsafe { fmi2DoStep(self.fmu.c(), self.time, STEP_S, 1) };
        assert_eq!(st, fmi2OK, "{:?}", self.fmu.messages());
        let out_vrs = ["CL", "CM", "CD"].map(vr);
        let mut out = [0.0; 3];
        // SAFETY: the component is live; 3 value references, 3 writable values.
        let st = unsafe { fmi2GetReal(self.fmu.c(), out_vrs.as_ptr(), 3, out.as_mut_ptr()) };
        assert_eq!(st, fmi2OK);
        self.bits.push(out.map(f64::to_bits));
        self.time += STEP_S;
    }
}

const INPUTS: [&str; 8] =
    ["pitch", "pitch_rate", "pitch_acceleration", "plunge", "plunge_velocity", "plunge_acceleration", "velocity", "velocity_rate"];

/// Instantiates instances `range`, steps them all step by step (as a rotor host steps its
/// sections), and returns each one's output bits.
fn run(range: std::ops::Range<usize>) -> Vec<Vec<[u64; 3]>> {
    let mut all: Vec<Running> = range.map(Running::new).collect();
    for _ in 0..STEPS {
        for r in all.iter_mut() {
            r.step();
        }
    }
    all.into_iter().map(|r| r.bits).collect()
}

#[test]
fn parallel_instances_are_bit_identical_to_sequential() {
    let sequential = run(0..INSTANCES);

    let threads = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1).max(2);
    let chunk = INSTANCES.div_ceil(threads);
    let parallel: Vec<Vec<[u64; 3]>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|k| {
                let range = (k * chunk).min(INSTANCES)..((k + 1) * chunk).min(INSTANCES);
                s.spawn(move || run(range))
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("a worker thread panicked")).collect()
    });

    assert_eq!(parallel.len(), INSTANCES);
    for (i, (a, b)) in sequential.iter().zip(&parallel).enumerate() {
        if let Some(k) = (0..STEPS).find(|&k| a[k] != b[k]) {
            panic!(
                "instance {i}: step {k} differs: sequential CL, CM, CD = {:?}, parallel = {:?}",
                a[k].map(f64::from_bits),
                b[k].map(f64::from_bits)
            );
        }
    }
    // The comparison means something only if the instances did different things.
    let finals: std::collections::HashSet<[u64; 3]> = sequential.iter().map(|b| b[STEPS - 1]).collect();
    assert!(finals.len() > INSTANCES / 2, "only {} distinct final outputs among {INSTANCES}", finals.len());
}
