//! A state serialized in one process resumes in another, bit-for-bit: this test binary
//! runs an instance, serializes it to a file, and starts itself again as a second
//! process (other addresses, other heap) that deserializes the bytes into a fresh
//! instance and continues; both continuations must agree to the last bit.
//!
//! Truth: docs/contract.md, section "FMU state" (a state restored into an instance in
//! another process continues bit for bit) and FMI 2.0 §2.1.8 (serialized states may be stored and used later,
//! by another process).

mod host;

use host::*;
use std::path::PathBuf;
use std::process::Command;

const BEFORE: usize = 150;
const AFTER: usize = 150;
const CHILD: &str = "child_resumes_a_state_from_another_process";

/// Trace and final state, as bytes: per step, every computed value's bits (LE).
fn encode(trace: &[Vec<u64>], end: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    out.extend_from_slice(&(trace.len() as u64).to_le_bytes());
    for row in trace {
        out.extend_from_slice(&(row.len() as u64).to_le_bytes());
        row.iter().for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    }
    out.extend_from_slice(end);
    out
}

/// The second process: only active when the parent set the environment.
#[test]
fn child_resumes_a_state_from_another_process() {
    let (Ok(model_id), Ok(input), Ok(output)) =
        (std::env::var("DS_CHILD_MODEL"), std::env::var("DS_CHILD_STATE"), std::env::var("DS_CHILD_OUT"))
    else {
        return; // run directly: nothing to do (the parent test starts this one)
    };
    let m = model(&model_id).expect("model");
    let bytes = std::fs::read(input).expect("read state");
    let host = Host::new(&m);
    host.ok(host.deserialize(&bytes), "deserialize in the child");
    let trace = host.run_computed(AFTER, H, 3);
    std::fs::write(output, encode(&trace, &host.serialize())).expect("write result");
}

#[test]
fn serialized_state_resumes_in_another_process_bit_for_bit() {
    let exe = std::env::current_exe().unwrap();
    let dir = std::env::temp_dir().join(format!("ds-processes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for m in models() {
        let host = Host::initialized(&m, 0.0, None);
        host.run(BEFORE, H, 3);
        let state = host.serialize();
        let here = encode(&host.run_computed(AFTER, H, 3), &host.serialize());

        let input: PathBuf = dir.join(format!("{}.state", m.id));
        let output: PathBuf = dir.join(format!("{}.out", m.id));
        std::fs::write(&input, &state).unwrap();
        let child = Command::new(&exe)
            .args(["--exact", CHILD, "--nocapture", "--test-threads=1"])
            .env("DS_CHILD_MODEL", m.id)
            .env("DS_CHILD_STATE", &input)
            .env("DS_CHILD_OUT", &output)
            .output()
            .expect("start the second process");
        assert!(
            child.status.success(),
            "{}: the second process failed ({}):\n{}{}",
            m.id,
            child.status,
            String::from_utf8_lossy(&child.stdout),
            String::from_utf8_lossy(&child.stderr)
        );
        let there = std::fs::read(&output).expect("the second process wrote no result");
        assert_eq!(there.len(), here.len(), "{}: different amounts of output", m.id);
        assert!(there == here, "{}: the continuation in another process differs", m.id);
        println!("{}: {} state bytes resumed in process 2, {AFTER} steps bit-for-bit", m.id, state.len());
    }
    let _ = std::fs::remove_dir_all(&dir);
}
