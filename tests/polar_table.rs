//! airfoil=table (issue 7) through the C API. Truth: the shipped table samples the
//! paper's Appendix I at M = 0.3 (scripts/make-naca0012-polar, an independent
//! transcription), so its loops must match airfoil=naca0012; every polar defect is an
//! fmi2Error that names the file and the line.

mod host;
use host::*;
use dynamic_stall::fmi2::types::fmi2Status::{self, *};
use std::io::Write;

const H: f64 = 0.00314;

fn shipped_polar() -> String {
    format!("{}/modelDescription/DynamicStall/resources/naca0012_M0.3.csv", env!("CARGO_MANIFEST_DIR"))
}

/// θ = 15 + 10 cos(kτ) deg, k = 0.1, V = 99 m/s, b = 0.2 m; (CL, CM, CD) over the third cycle.
fn loop_of(airfoil: i32, model: i32) -> Vec<(f64, f64, f64)> {
    let f = Host::dynamic_stall();
    assert_eq!(f.setup_experiment(None, 0.0, None), fmi2OK);
    assert_eq!(f.set_int("airfoil", airfoil), fmi2OK);
    assert_eq!(f.set_int("model", model), fmi2OK);
    assert_eq!(f.set_int("rates", 1), fmi2OK);
    assert_eq!(f.set_string("polar_file", &shipped_polar()), fmi2OK);
    assert_eq!(f.enter_initialization_mode(), fmi2OK, "{:?}", f.messages());
    assert_eq!(f.exit_initialization_mode(), fmi2OK);
    let omega = 0.1 * 99.0 / 0.2;
    let period = 2.0 * std::f64::consts::PI / omega;
    let n = (3.0 * period / H).ceil() as usize;
    let start = (2.0 * period / H) as usize;
    let mut out = Vec::new();
    for k in 0..n {
        let t = k as f64 * H;
        let (a0, a1) = (15f64.to_radians(), 10f64.to_radians());
        assert_eq!(f.set_real("pitch", a0 + a1 * (omega * t).cos()), fmi2OK);
        assert_eq!(f.set_real("pitch_rate", -a1 * omega * (omega * t).sin()), fmi2OK);
        assert_eq!(f.set_real("pitch_acceleration", -a1 * omega * omega * (omega * t).cos()), fmi2OK);
        if k >= start {
            out.push((f.real("CL"), f.real("CM"), f.real("CD")));
        }
        assert_eq!(f.step(t, H), fmi2OK, "{:?}", f.messages());
    }
    out
}

#[test]
fn the_shipped_table_reproduces_appendix_i_loops() {
    for model in [2, 3] {
        let analytic = loop_of(1, model);
        let table = loop_of(3, model);
        let worst = |pick: fn(&(f64, f64, f64)) -> f64| {
            analytic.iter().zip(&table).map(|(a, b)| (pick(a) - pick(b)).abs()).fold(0.0, f64::max)
        };
        let (dcl, dcm, dcd) = (worst(|x| x.0), worst(|x| x.1), worst(|x| x.2));
        eprintln!("model {model}: table vs naca0012, max |dCL| {dcl:.2e}, |dCM| {dcm:.2e}, |dCD| {dcd:.2e}");
        assert!(dcl < 2e-3 && dcm < 2e-3 && dcd < 2e-3, "model {model}: {dcl} {dcm} {dcd}");
    }
}

fn init_with_polar(text: Option<&str>, name: &str) -> (fmi2Status, Option<String>) {
    let dir = std::env::temp_dir().join(format!("ds-polar-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    if let Some(t) = text {
        std::fs::File::create(&path).unwrap().write_all(t.as_bytes()).unwrap();
    }
    let f = Host::dynamic_stall();
    assert_eq!(f.set_int("airfoil", 3), fmi2OK);
    assert_eq!(f.set_string("polar_file", path.to_str().unwrap()), fmi2OK);
    let st = f.enter_initialization_mode();
    (st, f.last_error())
}

#[test]
fn polar_defects_are_errors_naming_file_and_line() {
    let good_rows = "0,0,0.01,0\n1,0.1,0.01,0\n2,0.2,0.01,0\n3,0.3,0.01,0\n4,0.4,0.01,0\n";
    let cases: Vec<(Option<String>, &str, &str)> = vec![
        (None, "missing.csv", "cannot be read"),
        (Some(format!("alpha,cl,cd,cm\n{good_rows}")), "header.csv", "line 1"),
        (Some(format!("# c\nalpha_deg,cl,cd,cm\n0,0,0.01,0\n1,abc,0.01,0\n{good_rows}")), "number.csv", "line 4"),
        (Some("alpha_deg,cl,cd,cm\n0,0,0.01,0\n1,nan,0.01,0\n".into()), "finite.csv", "line 3"),
        (Some("alpha_deg,cl,cd,cm\n0,0,0.01,0\n2,0.2,0.01,0\n1,0.1,0.01,0\n3,0.3,0.01,0\n4,0.4,0.01,0\n".into()), "order.csv", "line 4"),
        (Some("alpha_deg,cl,cd,cm\n0,0,0.01,0\n1,0.1,0.01,0\n".into()), "few.csv", "at least"),
        (Some("alpha_deg,cl,cd,cm\n0,1,0.01,0\n1,1.1,0.01,0\n2,1.2,0.01,0\n3,1.3,0.01,0\n4,1.4,0.01,0\n".into()), "attached.csv", "no attached range"),
    ];
    for (text, name, needle) in cases {
        let (st, e) = init_with_polar(text.as_deref(), name);
        assert_eq!(st, fmi2Error, "{name}");
        let e = e.unwrap();
        assert!(e.contains(name) && e.contains(needle), "{name}: {e}");
    }
    let (st, _) = init_with_polar(Some(&format!("alpha_deg,cl,cd,cm\n{good_rows}")), "ok.csv");
    assert_eq!(st, fmi2OK);
}

#[test]
fn a_table_state_restores_into_a_fresh_instance_without_the_file() {
    let f = Host::dynamic_stall();
    assert_eq!(f.set_int("airfoil", 3), fmi2OK);
    assert_eq!(f.set_string("polar_file", &shipped_polar()), fmi2OK);
    assert_eq!(f.enter_initialization_mode(), fmi2OK);
    assert_eq!(f.exit_initialization_mode(), fmi2OK);
    for k in 0..50 {
        assert_eq!(f.set_real("pitch", 0.3 + 0.001 * k as f64), fmi2OK);
        assert_eq!(f.step(k as f64 * H, H), fmi2OK);
    }
    let bytes = f.serialize();
    let g = Host::dynamic_stall();
    assert_eq!(g.deserialize(&bytes), fmi2OK, "{:?}", g.messages());
    for k in 50..80 {
        for x in [&f, &g] {
            assert_eq!(x.set_real("pitch", 0.3 - 0.002 * k as f64), fmi2OK);
            assert_eq!(x.step(k as f64 * H, H), fmi2OK);
        }
        assert_eq!(f.real("CL").to_bits(), g.real("CL").to_bits());
    }
}
