//! `package-fmu`: writes an FMI 2.0 .fmu archive (a zip) from a built shared library,
//! its modelDescription.xml, its HTML documentation and optional resources. Plain std + zip.
//!
//! The tool is generic: one library can be packaged under several model identifiers
//! (DynamicStall, AirfoilSection), each call writing one archive. Layout written:
//!
//! ```text
//! modelDescription.xml
//! binaries/linux64/<model-identifier>.so
//! documentation/index.html          (from --documentation)
//! documentation/<name>              (each --documentation-extra file)
//! resources/...                     (the tree under --resources, when given)
//! ```
//!
//! Entries are written in that order with a fixed timestamp (1980-01-01), so the same
//! inputs give the same bytes. The archive is written to `<out>.partial` and renamed into
//! place, so a failed run never leaves a half-written .fmu behind.

use std::collections::BTreeSet;
use std::fmt;
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

const USAGE: &str = "\
usage: package-fmu --model-identifier ID --library LIB.so --model-description XML
                   --out FILE.fmu [--documentation HTML] [--documentation-extra FILE...]
                   [--resources DIR] [--platform linux64]

Writes an FMI 2.0 archive:
  modelDescription.xml               from --model-description (its modelIdentifier must be ID)
  binaries/<platform>/ID.so          from --library (an ELF shared object)
  documentation/index.html           from --documentation
  documentation/<file name>          from each --documentation-extra (repeatable, or several
                                     file names after one flag)
  resources/...                      the tree under --resources
";

/// Everything that can go wrong, each with the file or argument it concerns.
#[derive(Debug)]
enum PackageError {
    Usage(String),
    MissingFile {
        what: &'static str,
        path: PathBuf,
    },
    Io {
        action: String,
        path: PathBuf,
        source: io::Error,
    },
    Invalid {
        path: PathBuf,
        reason: String,
    },
    Zip {
        path: PathBuf,
        source: zip::result::ZipError,
    },
}

impl fmt::Display for PackageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PackageError::Usage(msg) => write!(f, "{msg}\n\n{USAGE}"),
            PackageError::MissingFile { what, path } => {
                write!(f, "{what} not found: {}", path.display())
            }
            PackageError::Io {
                action,
                path,
                source,
            } => {
                write!(f, "cannot {action} {}: {source}", path.display())
            }
            PackageError::Invalid { path, reason } => write!(f, "{}: {reason}", path.display()),
            PackageError::Zip { path, source } => {
                write!(f, "cannot write archive {}: {source}", path.display())
            }
        }
    }
}

/// The parsed command line.
#[derive(Debug, Default)]
struct PackageArgs {
    model_identifier: String,
    library: PathBuf,
    model_description: PathBuf,
    documentation: Option<PathBuf>,
    documentation_extra: Vec<PathBuf>,
    resources: Option<PathBuf>,
    platform: String,
    out: PathBuf,
}

#[derive(Debug)]
enum Parsed {
    Run(PackageArgs),
    Help,
}

fn parse_args(args: &[String]) -> Result<Parsed, PackageError> {
    let mut model_identifier = None;
    let mut library = None;
    let mut model_description = None;
    let mut documentation = None;
    let mut documentation_extra = Vec::new();
    let mut resources = None;
    let mut platform = None;
    let mut out = None;

    let mut i = 0;
    while i < args.len() {
        let flag = args[i].as_str();
        // `--flag=value` is accepted as well as `--flag value`.
        let (name, inline_value) = match flag.split_once('=') {
            Some((n, v)) if n.starts_with("--") => (n, Some(v.to_string())),
            _ => (flag, None),
        };
        i += 1;
        if name == "-h" || name == "--help" {
            return Ok(Parsed::Help);
        }
        if name == "--documentation-extra" {
            let before = documentation_extra.len();
            if let Some(v) = inline_value {
                documentation_extra.push(PathBuf::from(v));
            } else {
                while i < args.len() && !args[i].starts_with("--") {
                    documentation_extra.push(PathBuf::from(&args[i]));
                    i += 1;
                }
            }
            if documentation_extra.len() == before {
                return Err(PackageError::Usage(
                    "--documentation-extra needs at least one file".into(),
                ));
            }
            continue;
        }
        let slot: &mut Option<String> = match name {
            "--model-identifier" => &mut model_identifier,
            "--library" => &mut library,
            "--model-description" => &mut model_description,
            "--documentation" => &mut documentation,
            "--resources" => &mut resources,
            "--platform" => &mut platform,
            "--out" => &mut out,
            other => return Err(PackageError::Usage(format!("unknown argument '{other}'"))),
        };
        let value = match inline_value {
            Some(v) => v,
            None => {
                if i >= args.len() || args[i].starts_with("--") {
                    return Err(PackageError::Usage(format!("{name} needs a value")));
                }
                i += 1;
                args[i - 1].clone()
            }
        };
        if value.is_empty() {
            return Err(PackageError::Usage(format!(
                "{name} needs a non-empty value"
            )));
        }
        if slot.replace(value).is_some() {
            return Err(PackageError::Usage(format!("{name} given twice")));
        }
    }

    let required = |v: Option<String>, name: &str| {
        v.ok_or_else(|| PackageError::Usage(format!("missing required argument {name}")))
    };
    let model_identifier = required(model_identifier, "--model-identifier")?;
    if !model_identifier
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || c == '_')
        || model_identifier.starts_with(|c: char| c.is_ascii_digit())
    {
        return Err(PackageError::Usage(format!(
            "--model-identifier '{model_identifier}' is not a valid C identifier"
        )));
    }
    let platform = platform.unwrap_or_else(|| "linux64".to_string());
    if platform.is_empty() || platform.contains(['/', '\\']) || platform.contains("..") {
        return Err(PackageError::Usage(format!(
            "--platform '{platform}' is not a platform name"
        )));
    }
    Ok(Parsed::Run(PackageArgs {
        model_identifier,
        library: required(library, "--library")?.into(),
        model_description: required(model_description, "--model-description")?.into(),
        documentation: documentation.map(PathBuf::from),
        documentation_extra,
        resources: resources.map(PathBuf::from),
        platform,
        out: required(out, "--out")?.into(),
    }))
}

/// One file to be stored: where it comes from, where it goes in the archive, its mode.
struct Entry {
    source: PathBuf,
    archive_path: String,
    unix_mode: u32,
}

fn require_file(what: &'static str, path: &Path) -> Result<(), PackageError> {
    match fs::metadata(path) {
        Ok(m) if m.is_file() => Ok(()),
        Ok(_) => Err(PackageError::Invalid {
            path: path.to_path_buf(),
            reason: format!("{what} is not a regular file"),
        }),
        Err(e) if e.kind() == io::ErrorKind::NotFound => Err(PackageError::MissingFile {
            what,
            path: path.to_path_buf(),
        }),
        Err(e) => Err(PackageError::Io {
            action: format!("read {what}"),
            path: path.to_path_buf(),
            source: e,
        }),
    }
}

fn read(what: &str, path: &Path) -> Result<Vec<u8>, PackageError> {
    fs::read(path).map_err(|e| PackageError::Io {
        action: format!("read {what}"),
        path: path.to_path_buf(),
        source: e,
    })
}

/// The modelDescription must be UTF-8 XML for FMI 2.0 whose CoSimulation (or
/// ModelExchange) element names this model identifier, so that the archive and the
/// library name agree.
fn check_model_description(path: &Path, model_identifier: &str) -> Result<(), PackageError> {
    let bytes = read("model description", path)?;
    let invalid = |reason: String| PackageError::Invalid {
        path: path.to_path_buf(),
        reason,
    };
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| invalid(format!("model description is not UTF-8 ({e})")))?;
    if !text.contains("<fmiModelDescription") {
        return Err(invalid("no <fmiModelDescription> element".into()));
    }
    if !(text.contains("fmiVersion=\"2.0\"") || text.contains("fmiVersion='2.0'")) {
        return Err(invalid("fmiVersion is not \"2.0\"".into()));
    }
    let identifiers: Vec<&str> = text
        .match_indices("modelIdentifier=")
        .filter_map(|(at, key)| {
            let rest = &text[at + key.len()..];
            let quote = rest.chars().next()?;
            if quote != '"' && quote != '\'' {
                return None;
            }
            rest[1..].split(quote).next()
        })
        .collect();
    if identifiers.is_empty() {
        return Err(invalid("no modelIdentifier attribute".into()));
    }
    if !identifiers.iter().all(|id| *id == model_identifier) {
        return Err(invalid(format!(
            "modelIdentifier {:?} does not match --model-identifier '{model_identifier}'",
            identifiers
        )));
    }
    Ok(())
}

/// The library must be an ELF shared object (the first bytes say so).
fn check_library(path: &Path) -> Result<(), PackageError> {
    let mut head = [0u8; 18];
    let bytes = read("library", path)?;
    let n = bytes.len().min(head.len());
    head[..n].copy_from_slice(&bytes[..n]);
    const ET_DYN: u16 = 3;
    let elf_type = u16::from_le_bytes([head[16], head[17]]);
    if n < head.len() || &head[..4] != b"\x7fELF" || elf_type != ET_DYN {
        return Err(PackageError::Invalid {
            path: path.to_path_buf(),
            reason: "library is not an ELF shared object (.so)".into(),
        });
    }
    Ok(())
}

/// Every regular file under `dir`, as (path on disk, path relative to `dir` with '/'),
/// sorted so that the archive order does not depend on the file system.
fn walk_resources(dir: &Path) -> Result<Vec<(PathBuf, String)>, PackageError> {
    let mut found = Vec::new();
    let mut pending = vec![(dir.to_path_buf(), String::new())];
    while let Some((folder, prefix)) = pending.pop() {
        let listing = fs::read_dir(&folder).map_err(|e| PackageError::Io {
            action: "list resources folder".into(),
            path: folder.clone(),
            source: e,
        })?;
        for item in listing {
            let item = item.map_err(|e| PackageError::Io {
                action: "list resources folder".into(),
                path: folder.clone(),
                source: e,
            })?;
            let path = item.path();
            let name = item
                .file_name()
                .into_string()
                .map_err(|_| PackageError::Invalid {
                    path: path.clone(),
                    reason: "file name is not UTF-8".into(),
                })?;
            let relative = if prefix.is_empty() {
                name
            } else {
                format!("{prefix}/{name}")
            };
            // Follow symbolic links: metadata() of the target.
            let meta = fs::metadata(&path).map_err(|e| PackageError::Io {
                action: "read".into(),
                path: path.clone(),
                source: e,
            })?;
            if meta.is_dir() {
                pending.push((path, relative));
            } else if meta.is_file() {
                found.push((path, relative));
            }
        }
    }
    found.sort_by(|a, b| a.1.cmp(&b.1));
    Ok(found)
}

/// Checks every input and lists the archive's entries in their order.
fn plan(args: &PackageArgs) -> Result<Vec<Entry>, PackageError> {
    require_file("model description", &args.model_description)?;
    require_file("library", &args.library)?;
    check_model_description(&args.model_description, &args.model_identifier)?;
    check_library(&args.library)?;

    let mut entries = vec![
        Entry {
            source: args.model_description.clone(),
            archive_path: "modelDescription.xml".into(),
            unix_mode: 0o644,
        },
        Entry {
            source: args.library.clone(),
            archive_path: format!("binaries/{}/{}.so", args.platform, args.model_identifier),
            unix_mode: 0o755,
        },
    ];

    if let Some(doc) = &args.documentation {
        require_file("documentation", doc)?;
        entries.push(Entry {
            source: doc.clone(),
            archive_path: "documentation/index.html".into(),
            unix_mode: 0o644,
        });
    }
    for extra in &args.documentation_extra {
        require_file("documentation extra file", extra)?;
        let name =
            extra
                .file_name()
                .and_then(|n| n.to_str())
                .ok_or_else(|| PackageError::Invalid {
                    path: extra.clone(),
                    reason: "documentation extra file has no UTF-8 file name".into(),
                })?;
        entries.push(Entry {
            source: extra.clone(),
            archive_path: format!("documentation/{name}"),
            unix_mode: 0o644,
        });
    }
    if let Some(dir) = &args.resources {
        match fs::metadata(dir) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => {
                return Err(PackageError::Invalid {
                    path: dir.clone(),
                    reason: "resources is not a folder".into(),
                })
            }
            Err(_) => {
                return Err(PackageError::MissingFile {
                    what: "resources folder",
                    path: dir.clone(),
                })
            }
        }
        for (source, relative) in walk_resources(dir)? {
            entries.push(Entry {
                source,
                archive_path: format!("resources/{relative}"),
                unix_mode: 0o644,
            });
        }
    }

    let mut seen = BTreeSet::new();
    for entry in &entries {
        if !seen.insert(entry.archive_path.as_str()) {
            return Err(PackageError::Invalid {
                path: entry.source.clone(),
                reason: format!("would be stored twice as {}", entry.archive_path),
            });
        }
    }
    Ok(entries)
}

fn write_archive(entries: &[Entry], out: &Path) -> Result<u64, PackageError> {
    if let Some(parent) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        fs::create_dir_all(parent).map_err(|e| PackageError::Io {
            action: "create folder".into(),
            path: parent.to_path_buf(),
            source: e,
        })?;
    }
    let mut partial = out.as_os_str().to_owned();
    partial.push(".partial");
    let partial = PathBuf::from(partial);

    let result = (|| {
        let file = fs::File::create(&partial).map_err(|e| PackageError::Io {
            action: "create".into(),
            path: partial.clone(),
            source: e,
        })?;
        let mut zip = ZipWriter::new(io::BufWriter::new(file));
        let zip_err = |source| PackageError::Zip {
            path: out.to_path_buf(),
            source,
        };
        for entry in entries {
            let data = read("file", &entry.source)?;
            let options = SimpleFileOptions::default()
                .compression_method(CompressionMethod::Deflated)
                .last_modified_time(DateTime::default())
                .unix_permissions(entry.unix_mode)
                .large_file(data.len() as u64 >= u32::MAX as u64);
            zip.start_file(entry.archive_path.as_str(), options)
                .map_err(zip_err)?;
            zip.write_all(&data).map_err(|e| PackageError::Io {
                action: "write".into(),
                path: partial.clone(),
                source: e,
            })?;
        }
        let mut writer = zip.finish().map_err(zip_err)?;
        writer.flush().map_err(|e| PackageError::Io {
            action: "write".into(),
            path: partial.clone(),
            source: e,
        })?;
        Ok(())
    })();
    if let Err(e) = result {
        let _ = fs::remove_file(&partial);
        return Err(e);
    }
    fs::rename(&partial, out).map_err(|e| PackageError::Io {
        action: "move the archive into place as".into(),
        path: out.to_path_buf(),
        source: e,
    })?;
    fs::metadata(out)
        .map(|m| m.len())
        .map_err(|e| PackageError::Io {
            action: "read".into(),
            path: out.to_path_buf(),
            source: e,
        })
}

fn run(args: &[String]) -> Result<(), PackageError> {
    let args = match parse_args(args)? {
        Parsed::Help => {
            print!("{USAGE}");
            return Ok(());
        }
        Parsed::Run(a) => a,
    };
    let entries = plan(&args)?;
    let size = write_archive(&entries, &args.out)?;
    eprintln!(
        "package-fmu: wrote {} ({} files, {} bytes)",
        args.out.display(),
        entries.len(),
        size
    );
    for entry in &entries {
        eprintln!("  {}", entry.archive_path);
    }
    Ok(())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e @ PackageError::Usage(_)) => {
            eprintln!("package-fmu: {e}");
            ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("package-fmu: error: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn strings(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn parses_all_flags() {
        let parsed = parse_args(&strings(&[
            "--model-identifier",
            "DynamicStall",
            "--library",
            "a.so",
            "--model-description",
            "md.xml",
            "--documentation",
            "d.html",
            "--documentation-extra",
            "x.png",
            "y.png",
            "--resources=res",
            "--out",
            "o.fmu",
        ]))
        .unwrap();
        let Parsed::Run(a) = parsed else {
            panic!("expected Run")
        };
        assert_eq!(a.model_identifier, "DynamicStall");
        assert_eq!(
            a.documentation_extra,
            vec![PathBuf::from("x.png"), PathBuf::from("y.png")]
        );
        assert_eq!(a.resources, Some(PathBuf::from("res")));
        assert_eq!(a.platform, "linux64");
    }

    #[test]
    fn rejects_missing_and_unknown_arguments() {
        let missing = parse_args(&strings(&["--library", "a.so"])).unwrap_err();
        assert!(
            missing.to_string().contains("--model-identifier"),
            "{missing}"
        );
        let unknown = parse_args(&strings(&["--frobnicate"])).unwrap_err();
        assert!(unknown.to_string().contains("--frobnicate"), "{unknown}");
        let no_value = parse_args(&strings(&["--out"])).unwrap_err();
        assert!(
            no_value.to_string().contains("--out needs a value"),
            "{no_value}"
        );
        let twice = parse_args(&strings(&["--out", "a", "--out", "b"])).unwrap_err();
        assert!(twice.to_string().contains("twice"), "{twice}");
        let bad_id = parse_args(&strings(&["--model-identifier", "a-b"])).unwrap_err();
        assert!(bad_id.to_string().contains("C identifier"), "{bad_id}");
    }
}
