//! `aeroelastic-monolithic`: the paper's aeroelastic case (Section III.B) integrated as one
//! system (`dynamic_stall::aeroelastic`), the cross-check of the FMU co-simulation.
//! Writes a CSV time series, or with `--benettin` the largest Lyapunov exponent as JSON.

use std::fmt::Write as _;
use std::io::{self, BufWriter, Write};
use std::process::ExitCode;

use dynamic_stall::aero::ModelKind;
use dynamic_stall::aeroelastic::{benettin, simulate, Aeroelastic, BenettinSettings, DivergenceBounds};
use dynamic_stall::typical_section::SectionState;

const USAGE: &str = "\
usage: aeroelastic-monolithic [options]
  --model M            quasi_steady | petot | modified (default modified)
  --cg-offset X        centre of mass aft of the elastic axis, fraction of chord (default 0)
  --duration S         simulated time, s (default 20)
  --step S             output step, s (default 0.00314, the paper's)
  --max-step S         largest RK4 substep, s (default: the step)
  --plain-rk4          no substeps for RK4 stability (the paper's fixed-step RK4)
  --plunge-start M     h(0), m (default 0)      --twist-start RAD   phi(0), rad (default 0)
  --plunge-damping C   N.s/m (default 0)        --twist-damping C   N.m.s/rad (default 0)
  --out FILE           CSV file (default: standard output)
  --every N            write every N-th sample (default 1)
  --summary FILE       JSON summary of the run (steps, substeps, divergence)
  --benettin           largest Lyapunov exponent (Benettin) as JSON on standard output:
     --transient S     discarded time before averaging (default 20)
     --averaging S     averaging time (default 100)
     --renorm-steps N  steps between renormalizations (default 10)
     --d0 D            weighted distance of the neighbour (default 1e-7)
     --blocks N        sub-estimates for the spread (default 5)
CSV columns: t,h,hd,hdd,phi,phid,phidd,CL,CM (SI: m, m/s, m/s2, rad, rad/s, rad/s2).
";

struct Options {
    model: ModelKind,
    cg_offset: f64,
    duration: f64,
    step: f64,
    max_step: Option<f64>,
    plain_rk4: bool,
    plunge_start: f64,
    twist_start: f64,
    plunge_damping: f64,
    twist_damping: f64,
    out: Option<String>,
    every: usize,
    summary: Option<String>,
    benettin: bool,
    transient: f64,
    averaging: f64,
    renorm_steps: usize,
    d0: f64,
    blocks: usize,
}

fn parse() -> Result<Options, String> {
    let mut o = Options {
        model: ModelKind::Modified,
        cg_offset: 0.0,
        duration: 20.0,
        step: 0.00314,
        max_step: None,
        plain_rk4: false,
        plunge_start: 0.0,
        twist_start: 0.0,
        plunge_damping: 0.0,
        twist_damping: 0.0,
        out: None,
        every: 1,
        summary: None,
        benettin: false,
        transient: 20.0,
        averaging: 100.0,
        renorm_steps: 10,
        d0: 1e-7,
        blocks: 5,
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = |name: &str| args.next().ok_or_else(|| format!("{name} needs a value"));
        let number = |name: &str, s: String| -> Result<f64, String> {
            s.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| format!("{name} {s}: not a number"))
        };
        match a.as_str() {
            "-h" | "--help" => return Err(String::new()),
            "--model" => {
                o.model = match value(&a)?.as_str() {
                    "quasi_steady" => ModelKind::QuasiSteady,
                    "petot" => ModelKind::Petot,
                    "modified" => ModelKind::Modified,
                    m => return Err(format!("--model {m}: one of quasi_steady, petot, modified")),
                }
            }
            "--cg-offset" => o.cg_offset = number(&a, value(&a)?)?,
            "--duration" => o.duration = number(&a, value(&a)?)?,
            "--step" => o.step = number(&a, value(&a)?)?,
            "--max-step" => o.max_step = Some(number(&a, value(&a)?)?),
            "--plain-rk4" => o.plain_rk4 = true,
            "--plunge-start" => o.plunge_start = number(&a, value(&a)?)?,
            "--twist-start" => o.twist_start = number(&a, value(&a)?)?,
            "--plunge-damping" => o.plunge_damping = number(&a, value(&a)?)?,
            "--twist-damping" => o.twist_damping = number(&a, value(&a)?)?,
            "--out" => o.out = Some(value(&a)?),
            "--every" => o.every = number(&a, value(&a)?)?.max(1.0) as usize,
            "--summary" => o.summary = Some(value(&a)?),
            "--benettin" => o.benettin = true,
            "--transient" => o.transient = number(&a, value(&a)?)?,
            "--averaging" => o.averaging = number(&a, value(&a)?)?,
            "--renorm-steps" => o.renorm_steps = number(&a, value(&a)?)?.max(1.0) as usize,
            "--d0" => o.d0 = number(&a, value(&a)?)?,
            "--blocks" => o.blocks = number(&a, value(&a)?)?.max(1.0) as usize,
            _ => return Err(format!("unknown argument {a}")),
        }
    }
    if !(o.step > 0.0 && o.duration >= 0.0) {
        return Err("--step must be > 0 and --duration >= 0".into());
    }
    Ok(o)
}

fn json_number(x: f64) -> String {
    if x.is_finite() {
        format!("{x:e}")
    } else {
        "null".into()
    }
}

fn json_string(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "\\u{:04x}", c as u32);
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn diverged_json(d: &Option<(f64, String)>) -> (String, String) {
    match d {
        Some((t, why)) => (json_number(*t), json_string(why)),
        None => ("null".into(), "null".into()),
    }
}

fn run(o: &Options) -> Result<(), String> {
    let mut sys = Aeroelastic::paper(o.model, o.cg_offset);
    sys.max_step_s = o.max_step.unwrap_or(o.step);
    sys.stability_substeps = !o.plain_rk4;
    sys.section.plunge_damping_nspm = o.plunge_damping;
    sys.section.twist_damping_nmsprad = o.twist_damping;
    sys.section.validate().map_err(|e| e.0)?;
    sys.aero.validate().map_err(|e| e.0)?;
    let x0 = Aeroelastic::initial(SectionState::new(o.plunge_start, 0.0, o.twist_start, 0.0));
    if o.benettin {
        let settings = BenettinSettings {
            step_s: o.step,
            transient_s: o.transient,
            averaging_s: o.averaging,
            renorm_steps: o.renorm_steps,
            d0: o.d0,
            blocks: o.blocks,
            displaced: 2,
        };
        let b = benettin(&sys, x0, &settings);
        let blocks: Vec<String> = b.block_exponents_per_s.iter().map(|x| json_number(*x)).collect();
        let (dt, dw) = diverged_json(&b.diverged);
        println!(
            "{{\"lyapunov_per_s\": {}, \"block_exponents_per_s\": [{}], \"transient_s\": {}, \"averaging_s\": {}, \
             \"renormalization_s\": {}, \"d0\": {}, \"step_s\": {}, \"diverged_at_s\": {dt}, \"diverged_reason\": {dw}}}",
            json_number(b.exponent_per_s),
            blocks.join(", "),
            json_number(b.transient_s),
            json_number(b.averaging_s),
            json_number(b.renormalization_s),
            json_number(o.d0),
            json_number(o.step)
        );
        return Ok(());
    }
    let sink: Box<dyn Write> = match &o.out {
        Some(path) => Box::new(std::fs::File::create(path).map_err(|e| format!("{path}: {e}"))?),
        None => Box::new(io::stdout().lock()),
    };
    let mut w = BufWriter::new(sink);
    let mut io_error: Option<io::Error> = None;
    let _ = writeln!(w, "t,h,hd,hdd,phi,phid,phidd,CL,CM");
    let n = (o.duration / o.step).round() as usize;
    let mut k = 0usize;
    let outcome = simulate(&sys, x0, o.step, n, DivergenceBounds::default(), |s| {
        if k.is_multiple_of(o.every) && io_error.is_none() {
            let x = &s.state;
            if let Err(e) = writeln!(
                w,
                "{:.6},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
                s.t, x[0], x[1], s.accelerations[0], x[2], x[3], s.accelerations[1], s.cl, s.cm
            ) {
                io_error = Some(e);
            }
        }
        k += 1;
    });
    w.flush().map_err(|e| format!("writing the CSV: {e}"))?;
    if let Some(e) = io_error {
        return Err(format!("writing the CSV: {e}"));
    }
    if let Some((t, why)) = &outcome.diverged {
        eprintln!("aeroelastic-monolithic: diverged at t = {t} s: {why}");
    }
    if let Some(path) = &o.summary {
        let (dt, dw) = diverged_json(&outcome.diverged);
        let text = format!(
            "{{\"steps\": {}, \"substeps_max\": {}, \"step_s\": {}, \"max_step_s\": {}, \"plain_rk4\": {}, \
             \"diverged_at_s\": {dt}, \"diverged_reason\": {dw}}}\n",
            outcome.steps,
            outcome.substeps_max,
            json_number(o.step),
            json_number(sys.max_step_s),
            o.plain_rk4
        );
        std::fs::write(path, text).map_err(|e| format!("{path}: {e}"))?;
    }
    Ok(())
}

fn main() -> ExitCode {
    let o = match parse() {
        Ok(o) => o,
        Err(msg) if msg.is_empty() => {
            print!("{USAGE}");
            return ExitCode::SUCCESS;
        }
        Err(msg) => {
            eprintln!("aeroelastic-monolithic: {msg}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    match run(&o) {
        Ok(()) => ExitCode::SUCCESS,
        Err(msg) => {
            eprintln!("aeroelastic-monolithic: {msg}");
            ExitCode::FAILURE
        }
    }
}
