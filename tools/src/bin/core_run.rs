//! `core-run`: one harmonic case through the safe Rust model (`slave::DynamicStall` via the
//! `model::Model` trait, no FMI layer), written as CSV with full precision, so that
//! tests/python/test_core_vs_fmu.py can check that the FMU through fmpy gives the same numbers.

use std::io::{self, BufWriter, Write};
use std::process::ExitCode;

use dynamic_stall::model::{Environment, Model, NoLog};
use dynamic_stall::models::dynamic_stall::DynamicStall;
use dynamic_stall::variables::dynamic_stall::idx;

const USAGE: &str = "\
usage: core-run [options]
  --model M             quasi_steady | petot | modified (default modified)
  --airfoil A           naca0012 | naca23010 (default naca0012)
  --rates R             inputs | differentiate (default inputs)
  --semichord B         m (default: the FMU's start value)
  --mach-number M       fixed Mach number (sets mach_from_velocity = false);
                        default: M = velocity / speed_of_sound at every instant
  --max-step S          s (default: the FMU's start value)
  --omega W             rad/s, the one frequency of every harmonic below (default 0)
  --pitch-mean-deg X    theta = mean + amp cos(omega t + phase), deg (default 0)
  --pitch-amp-deg X     (default 0)
  --pitch-phase-deg X   (default 0)
  --plunge-amp X        h = amp sin(omega t + phase), m, positive down (default 0)
  --plunge-phase-deg X  (default 0)
  --velocity V0         V = V0 + amp cos(omega t), m/s (default 99)
  --velocity-amp X      m/s (default 0)
  --step H              communication step, s (default 0.00314)
  --steps N             communication steps (default 100)
  --out FILE            CSV file (default: standard output)
The run follows a host: at each t_k = k*step set the inputs of t_k (values and exact
rates), read every output, then step from t_k to t_(k+1). One CSV row per t_k: t, the
inputs set, and the outputs read (names as in the model description); every number in
Rust's shortest round-trip form.
";

const INPUTS: [(&str, usize); 8] = [
    ("pitch", idx::PITCH),
    ("pitch_rate", idx::PITCH_RATE),
    ("pitch_acceleration", idx::PITCH_ACCELERATION),
    ("plunge", idx::PLUNGE),
    ("plunge_velocity", idx::PLUNGE_VELOCITY),
    ("plunge_acceleration", idx::PLUNGE_ACCELERATION),
    ("velocity", idx::VELOCITY),
    ("velocity_rate", idx::VELOCITY_RATE),
];

const REAL_OUTPUTS: [(&str, usize); 17] = [
    ("CL", idx::CL),
    ("CM", idx::CM),
    ("CD", idx::CD),
    ("lift", idx::LIFT),
    ("moment", idx::MOMENT),
    ("drag", idx::DRAG),
    ("alpha_eff", idx::ALPHA_EFF),
    ("mach", idx::MACH),
    ("lift_circulatory_state", idx::LIFT_CIRCULATORY_STATE),
    ("lift_circulatory_rate", idx::LIFT_CIRCULATORY_RATE),
    ("lift_stall_state", idx::LIFT_STALL_STATE),
    ("lift_stall_rate", idx::LIFT_STALL_RATE),
    ("moment_stall_state", idx::MOMENT_STALL_STATE),
    ("moment_stall_rate", idx::MOMENT_STALL_RATE),
    ("drag_stall_state", idx::DRAG_STALL_STATE),
    ("drag_stall_rate", idx::DRAG_STALL_RATE),
    ("substeps", idx::SUBSTEPS),
];

struct Options {
    model: i32,
    airfoil: i32,
    rates: i32,
    semichord: Option<f64>,
    mach_number: Option<f64>,
    max_step: Option<f64>,
    omega: f64,
    pitch_mean_deg: f64,
    pitch_amp_deg: f64,
    pitch_phase_deg: f64,
    plunge_amp: f64,
    plunge_phase_deg: f64,
    velocity: f64,
    velocity_amp: f64,
    step: f64,
    steps: usize,
    out: Option<String>,
}

fn parse() -> Result<Options, String> {
    let mut o = Options {
        model: idx::MODEL_MODIFIED,
        airfoil: idx::AIRFOIL_NACA0012,
        rates: idx::RATES_INPUTS,
        semichord: None,
        mach_number: None,
        max_step: None,
        omega: 0.0,
        pitch_mean_deg: 0.0,
        pitch_amp_deg: 0.0,
        pitch_phase_deg: 0.0,
        plunge_amp: 0.0,
        plunge_phase_deg: 0.0,
        velocity: 99.0,
        velocity_amp: 0.0,
        step: 0.00314,
        steps: 100,
        out: None,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |name: &str| args.next().ok_or_else(|| format!("{name} needs a value"));
        let number = |name: &str, s: String| -> Result<f64, String> {
            s.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| format!("{name} {s}: not a number"))
        };
        let choice = |name: &str, s: String, items: &[(&str, i32)]| -> Result<i32, String> {
            items.iter().find(|(n, _)| *n == s).map(|(_, v)| *v).ok_or_else(|| {
                let names: Vec<&str> = items.iter().map(|(n, _)| *n).collect();
                format!("{name} {s}: one of {}", names.join(", "))
            })
        };
        match a.as_str() {
            "-h" | "--help" => return Err(String::new()),
            "--model" => {
                o.model = choice(
                    &a,
                    value(&a)?,
                    &[
                        ("quasi_steady", idx::MODEL_QUASI_STEADY),
                        ("petot", idx::MODEL_PETOT),
                        ("modified", idx::MODEL_MODIFIED),
                    ],
                )?
            }
            "--airfoil" => {
                o.airfoil = choice(
                    &a,
                    value(&a)?,
                    &[("naca0012", idx::AIRFOIL_NACA0012), ("naca23010", idx::AIRFOIL_NACA23010)],
                )?
            }
            "--rates" => {
                o.rates = choice(
                    &a,
                    value(&a)?,
                    &[("inputs", idx::RATES_INPUTS), ("differentiate", idx::RATES_DIFFERENTIATE)],
                )?
            }
            "--semichord" => o.semichord = Some(number(&a, value(&a)?)?),
            "--mach-number" => o.mach_number = Some(number(&a, value(&a)?)?),
            "--max-step" => o.max_step = Some(number(&a, value(&a)?)?),
            "--omega" => o.omega = number(&a, value(&a)?)?,
            "--pitch-mean-deg" => o.pitch_mean_deg = number(&a, value(&a)?)?,
            "--pitch-amp-deg" => o.pitch_amp_deg = number(&a, value(&a)?)?,
            "--pitch-phase-deg" => o.pitch_phase_deg = number(&a, value(&a)?)?,
            "--plunge-amp" => o.plunge_amp = number(&a, value(&a)?)?,
            "--plunge-phase-deg" => o.plunge_phase_deg = number(&a, value(&a)?)?,
            "--velocity" => o.velocity = number(&a, value(&a)?)?,
            "--velocity-amp" => o.velocity_amp = number(&a, value(&a)?)?,
            "--step" => o.step = number(&a, value(&a)?)?,
            "--steps" => {
                let s = value(&a)?;
                o.steps = s.parse().map_err(|_| format!("--steps {s}: not a whole number"))?
            }
            "--out" => o.out = Some(value(&a)?),
            _ => return Err(format!("unknown argument {a}")),
        }
    }
    if !(o.step > 0.0) {
        return Err("--step must be > 0".into());
    }
    Ok(o)
}

/// The eight inputs at `t`, in the order of `INPUTS`, with exact rates.
fn inputs_at(o: &Options, t: f64) -> [f64; 8] {
    let w = o.omega;
    let (mean, amp) = (o.pitch_mean_deg.to_radians(), o.pitch_amp_deg.to_radians());
    let pitch_arg = w * t + o.pitch_phase_deg.to_radians();
    let plunge_arg = w * t + o.plunge_phase_deg.to_radians();
    let h = o.plunge_amp;
    [
        mean + amp * pitch_arg.cos(),
        -amp * w * pitch_arg.sin(),
        -amp * w * w * pitch_arg.cos(),
        h * plunge_arg.sin(),
        h * w * plunge_arg.cos(),
        -h * w * w * plunge_arg.sin(),
        o.velocity + o.velocity_amp * (w * t).cos(),
        -o.velocity_amp * w * (w * t).sin(),
    ]
}

fn set_real(m: &mut DynamicStall, i: usize, x: f64) -> Result<(), String> {
    m.check_real(i, x).map_err(|e| e.0)?;
    m.set_real(i, x);
    Ok(())
}

fn run(o: &Options) -> Result<(), String> {
    let mut model = DynamicStall::new();
    let mut log = NoLog;
    // Parameters, as a host sets them before fmi2EnterInitializationMode.
    for (i, v) in [(idx::MODEL, o.model), (idx::AIRFOIL, o.airfoil), (idx::RATES, o.rates)] {
        model.check_integer(i, v).map_err(|e| e.0)?;
        model.set_integer(i, v);
    }
    if let Some(b) = o.semichord {
        set_real(&mut model, idx::SEMICHORD, b)?;
    }
    if let Some(m) = o.mach_number {
        model.set_boolean(idx::MACH_FROM_VELOCITY, false);
        set_real(&mut model, idx::MACH_NUMBER, m)?;
    }
    if let Some(s) = o.max_step {
        set_real(&mut model, idx::MAX_STEP, s)?;
    }
    let start_time = 0.0;
    model.enter_initialization(start_time, &Environment::default(), &mut log).map_err(|e| e.0)?;
    let start = inputs_at(o, start_time);
    for ((_, i), x) in INPUTS.iter().zip(start) {
        set_real(&mut model, *i, x)?;
    }
    model.exit_initialization(&mut log).map_err(|e| e.0)?;

    let sink: Box<dyn Write> = match &o.out {
        Some(path) => Box::new(std::fs::File::create(path).map_err(|e| format!("{path}: {e}"))?),
        None => Box::new(io::stdout().lock()),
    };
    let mut w = BufWriter::new(sink);
    let io = |e: io::Error| e.to_string();
    let mut header = vec!["t"];
    header.extend(INPUTS.iter().map(|(n, _)| *n));
    header.extend(REAL_OUTPUTS.iter().map(|(n, _)| *n));
    header.push("stalled");
    writeln!(w, "{}", header.join(",")).map_err(io)?;

    // The FMI layer's clock: fmi2DoStep(t, h) steps the model from the instance's time
    // and then sets that time to t + h (src/fmi2/instance.rs); mirrored here.
    let mut layer_time = start_time;
    for k in 0..=o.steps {
        let t = start_time + o.step * k as f64;
        let x = inputs_at(o, t);
        for ((_, i), v) in INPUTS.iter().zip(x) {
            set_real(&mut model, *i, v)?;
        }
        let mut row: Vec<String> = vec![format!("{t:?}")];
        row.extend(x.iter().map(|v| format!("{v:?}")));
        for (name, i) in REAL_OUTPUTS {
            let v = if i == idx::SUBSTEPS {
                model.get_integer(i).map_err(|e| e.0)? as f64
            } else {
                model.get_real(i).map_err(|e| format!("{name} at t = {t}: {}", e.0))?
            };
            row.push(format!("{v:?}"));
        }
        row.push(if model.get_boolean(idx::STALLED).map_err(|e| e.0)? { "1" } else { "0" }.into());
        writeln!(w, "{}", row.join(",")).map_err(io)?;
        if k < o.steps {
            let t_next = start_time + o.step * (k + 1) as f64;
            let h = t_next - t;
            model.do_step(layer_time, h, &mut log).map_err(|e| format!("step from t = {t} s by {h} s: {}", e.0))?;
            layer_time = t + h;
        }
    }
    w.flush().map_err(io)?;
    Ok(())
}

fn main() -> ExitCode {
    let o = match parse() {
        Ok(o) => o,
        Err(e) if e.is_empty() => {
            print!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            eprintln!("core-run: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    match run(&o) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("core-run: {e}");
            ExitCode::FAILURE
        }
    }
}
