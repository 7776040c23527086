//! `fmuResourceLocation` through fmi2Instantiate: a file:// URI with spaces, percent
//! escapes and non-ASCII characters finds a polar file in resources/; NULL, other schemes,
//! bad escapes and invalid UTF-8 are handled (a warning, then a clear error where the
//! resources are needed), never a crash.
//!
//! Truth: FMI 2.0 §2.1.5 (fmuResourceLocation is a URI per RFC 3986, may be NULL),
//! RFC 8089 (file URIs: file:///p, file:/p, file://localhost/p), RFC 3986 §2.1
//! (percent-encoding, UTF-8 octets), docs/contract.md, section "Variables" (polar_file: a file name inside the FMU's resources/).

mod host;

use dynamic_stall::fmi2::types::fmi2Status::{self, *};
use host::*;
use std::ffi::CString;
use std::path::{Path, PathBuf};

const POLAR: &str = "my polar (M0.3).csv";

/// A symmetric polar: attached flow to ±12°, then a soft stall (CSV as src/polar.rs reads it).
fn polar_text() -> String {
    let mut s = String::from("# a test polar\nalpha_deg,cl,cd,cm\n");
    for a in -20..=20 {
        let a = a as f64;
        let cl = if a.abs() <= 12.0 { 0.11 * a } else { a.signum() * (1.32 - 0.04 * (a.abs() - 12.0)) };
        s += &format!("{a},{cl},{},{}\n", 0.008 + 0.0004 * a * a, -0.002 * a);
    }
    s
}

/// RFC 3986 percent-encoding of a path: everything but unreserved characters and '/'.
fn escape(path: &Path) -> String {
    let mut out = String::new();
    for b in path.to_str().unwrap().bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            out.push(b as char);
        } else {
            out += &format!("%{b:02X}");
        }
    }
    out
}

/// A resources/ folder under a name with spaces, '%', '#', and non-ASCII letters.
fn resources_dir(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ds res {tag} 100% #1 Ünï ({})", std::process::id())).join("resources");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(POLAR), polar_text()).unwrap();
    dir
}

/// Instantiates DynamicStall with `location`, selects airfoil = table with `polar_file`,
/// and enters initialization: the status, and the log.
fn enter_with(location: Option<&[u8]>, polar_file: &str) -> (fmi2Status, Vec<host::Message>, Vec<host::Message>) {
    let m = model("DynamicStall").unwrap();
    let location = location.map(|l| CString::new(l.to_vec()).unwrap());
    let host = Host::instantiate(&m, location.as_deref(), true).expect("instantiate");
    let at_instantiation = host.messages();
    host.ok(host.set_int_vr(host.var("airfoil").value_reference, 3), "airfoil = table");
    host.ok(host.set_string_vr(host.var("polar_file").value_reference, polar_file), "polar_file");
    host.ok(host.setup_experiment(None, 0.0, None), "setup");
    let status = host.enter_initialization_mode();
    if status == fmi2OK {
        host.ok(host.exit_initialization_mode(), "exit");
        host.run(50, H, 0);
    }
    (status, at_instantiation, host.messages())
}

fn warned(msgs: &[host::Message]) -> bool {
    msgs.iter().any(|m| m.0 == fmi2Warning && m.2.contains("fmuResourceLocation"))
}

#[test]
fn file_uris_with_spaces_and_percent_escapes_find_the_resources() {
    let dir = resources_dir("a");
    let escaped = escape(&dir);
    let forms = [
        format!("file://{escaped}"),
        format!("file://{escaped}/"),
        format!("file://localhost{escaped}/"),
        format!("file://LOCALHOST{escaped}"),
        format!("file:{escaped}/"),
        // Lower-case hex digits are as good as upper-case ones.
        format!("file://{}", escaped.replace("%C3%9C", "%c3%9c")),
    ];
    for uri in &forms {
        let (status, at_instantiation, log) = enter_with(Some(uri.as_bytes()), POLAR);
        assert!(!warned(&at_instantiation), "{uri}: {at_instantiation:?}");
        assert_eq!(status, fmi2OK, "{uri}: {log:?}");
        assert!(log.iter().any(|m| m.2.contains(POLAR) && m.2.contains("rows")), "{uri}: polar not reported: {log:?}");
    }
    let _ = std::fs::remove_dir_all(dir.parent().unwrap());
}

/// Hosts that forget to escape: literal spaces and non-ASCII letters still work
/// (a literal '%' cannot: it starts an escape).
#[test]
fn unescaped_spaces_are_tolerated() {
    let dir = std::env::temp_dir().join(format!("ds plain Ü {}", std::process::id())).join("resources");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(POLAR), polar_text()).unwrap();
    let uri = format!("file://{}", dir.display());
    let (status, _, log) = enter_with(Some(uri.as_bytes()), POLAR);
    assert_eq!(status, fmi2OK, "{uri}: {log:?}");
    let _ = std::fs::remove_dir_all(dir.parent().unwrap());
}

/// NULL: legal; the FMU works, and only a polar_file inside resources/ is then an error
/// that says the host gave no resources. An absolute polar_file needs no resources.
#[test]
fn null_resource_location() {
    let dir = resources_dir("b");
    let (status, at_instantiation, log) = enter_with(None, POLAR);
    assert!(at_instantiation.is_empty(), "{at_instantiation:?}");
    assert_eq!(status, fmi2Error);
    let e = log.iter().rev().find(|m| m.0 == fmi2Error).unwrap();
    assert!(e.2.contains("polar_file") && e.2.contains(POLAR) && e.2.contains("not given by the host"), "{e:?}");
    let absolute = dir.join(POLAR);
    let (status, _, log) = enter_with(None, absolute.to_str().unwrap());
    assert_eq!(status, fmi2OK, "{log:?}");
    // Every model instantiates with NULL and runs.
    for m in models() {
        let host = Host::instantiate(&m, None, false).unwrap();
        host.init(0.0, None);
        host.run(10, H, 0);
    }
    let _ = std::fs::remove_dir_all(dir.parent().unwrap());
}

/// Locations that are not local file URIs: a warning at fmi2Instantiate naming the
/// location, the instance works, and resources/ is simply not available.
#[test]
fn unusable_locations_warn_and_never_crash() {
    let dir = resources_dir("c");
    let escaped = escape(&dir);
    let bad: Vec<Vec<u8>> = vec![
        b"http://example.invalid/resources/".to_vec(),
        b"file://server/share/resources".to_vec(),
        b"file:relative/resources".to_vec(),
        format!("file://{escaped}%zz/").into_bytes(),
        format!("file://{escaped}%2").into_bytes(),
        // %FF is not UTF-8 once decoded.
        b"file:///tmp/%FF%FE/resources".to_vec(),
        // The location string itself is not UTF-8.
        vec![b'f', b'i', b'l', b'e', b':', b'/', b'/', b'/', 0xff, 0xfe],
        b"".to_vec(),
        b"/tmp/no-scheme/resources".to_vec(),
    ];
    for location in &bad {
        let shown = String::from_utf8_lossy(location);
        let (status, at_instantiation, log) = enter_with(Some(location), POLAR);
        assert!(warned(&at_instantiation), "{shown}: no warning: {at_instantiation:?}");
        assert_eq!(status, fmi2Error, "{shown}: the polar cannot be found there: {log:?}");
        assert!(log.iter().any(|m| m.0 == fmi2Error && m.2.contains("polar_file")), "{shown}: {log:?}");
        for m in models() {
            let c = CString::new(location.clone()).unwrap();
            let host = Host::instantiate(&m, Some(&c), false).unwrap_or_else(|e| panic!("{shown}: {e:?}"));
            host.init(0.0, None);
            host.run(5, H, 0);
        }
    }
    // A location that decodes to a NUL byte: no crash, the file is just not there.
    let uri = format!("file://{escaped}%00/");
    let (status, _, _) = enter_with(Some(uri.as_bytes()), POLAR);
    assert_eq!(status, fmi2Error);
    let _ = std::fs::remove_dir_all(dir.parent().unwrap());
}

/// A malformed polar file in resources/ is an error that names the file and the line.
#[test]
fn malformed_polar_file_in_resources() {
    let dir = resources_dir("d");
    std::fs::write(dir.join("bad.csv"), "alpha_deg,cl,cd,cm\n0,0,0.01,0\n1,oops,0.01,0\n").unwrap();
    let uri = format!("file://{}/", escape(&dir));
    let (status, _, log) = enter_with(Some(uri.as_bytes()), "bad.csv");
    assert_eq!(status, fmi2Error);
    let e = log.iter().rev().find(|m| m.0 == fmi2Error).unwrap();
    assert!(e.2.contains("bad.csv") && e.2.contains("oops"), "{e:?}");
    let _ = std::fs::remove_dir_all(dir.parent().unwrap());
}
