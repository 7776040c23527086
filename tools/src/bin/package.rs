//! `package-fmu`: writes an FMI 2.0 .fmu archive (a zip) from one FMU folder of the
//! repository and the built shared library, or with `--fmi3` the FMI 3.0 archive of the same
//! folder. Plain std + zip.
//!
//! ```text
//! package-fmu --fmu-dir modelDescription/<ID> --library target/release/libdynamic_stall.so
//!             --out target/fmu/<ID>.fmu [--platform linux64]
//! package-fmu --fmi3 --fmu-dir modelDescription/<ID> --library target/release/libdynamic_stall.so
//!             --out target/fmu/fmi3/<ID>.fmu [--platform x86_64-linux]
//! ```
//!
//! FMI 3.0: the modelDescription.xml is the one build.rs generated from the folder's FMI 2.0
//! description (compiled into the library crate, `dynamic_stall::models::FMI3_DESCRIPTIONS`),
//! the library goes to `binaries/x86_64-linux/<ID>.so` (FMI 3.0 §2.5.1); documentation/ and
//! resources/ are the same.
//!
//! The folder `<ID>/` is laid out as the archive (FMI 2.0 standard, §2.3 "FMU
//! Distribution"):
//!
//! ```text
//! <ID>/modelDescription.xml    -> modelDescription.xml
//!                                 binaries/<platform>/<ID>.so   (from --library)
//! <ID>/documentation/...       -> documentation/...             (index.html is the entry point)
//! <ID>/resources/...           -> resources/...                 (optional)
//! ```
//!
//! §2.3 names the shared library of a Co-Simulation FMU after the `modelIdentifier`
//! attribute of `<CoSimulation>` (`binaries/linux64/<modelIdentifier>.so`); the tool reads
//! that attribute from the modelDescription.xml and requires it to equal the folder name,
//! so that the folder, the archive and the library agree. Anything else in the folder is
//! refused (it would not be packaged).
//!
//! Entries are written in the order above, each tree sorted by path, with a fixed
//! timestamp (1980-01-01), so the same inputs give the same bytes. The archive is written to
//! `<out>.partial` and renamed into place, so a failed run never leaves a half-written .fmu
//! behind.

use std::collections::BTreeSet;
use std::fmt;
use std::fs;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Parser;
use dynamic_stall_tools::cli;
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

/// Packages one FMU folder (`modelDescription/<ID>/`) and the shared library as an FMI 2.0
/// archive: modelDescription.xml, `binaries/<platform>/<ID>.so`, documentation/..., resources/...
/// (FMI 2.0 §2.3). `<ID>` is the CoSimulation modelIdentifier of the modelDescription.xml and
/// must equal the folder name. Exit codes: 0 written; 2 a bad argument; 1 packaging failed.
#[derive(Parser, Debug)]
#[command(name = "package-fmu", version)]
struct PackageArgs {
    /// The FMU folder: modelDescription.xml, documentation/ (index.html and its files), optionally resources/
    #[arg(long, value_name = "DIR")]
    fmu_dir: PathBuf,
    /// The shared library (an ELF .so), stored as `binaries/<platform>/<ID>.so`
    #[arg(long, value_name = "LIB.so")]
    library: PathBuf,
    /// The archive to write (written as FILE.partial, then renamed)
    #[arg(long, value_name = "FILE.fmu")]
    out: PathBuf,
    /// The platform folder under binaries/ (default: linux64 for FMI 2.0, x86_64-linux for FMI 3.0)
    #[arg(long, value_name = "NAME", value_parser = platform_name)]
    platform: Option<String>,
    /// Write the FMI 3.0 archive (its modelDescription.xml generated from the folder's FMI 2.0 one)
    #[arg(long)]
    fmi3: bool,
    /// A shared library the library depends on, stored beside it as `binaries/<platform>/PATH`
    /// (PATH relative, default the file's name; e.g. glibc-hwcaps/x86-64-v3/libX.so); repeatable
    #[arg(long, value_name = "LIB.so[=PATH]", value_parser = dependency)]
    dependency: Vec<(PathBuf, String)>,
}

/// `LIB.so` or `LIB.so=PATH`: the file and where it goes under `binaries/<platform>/`.
fn dependency(s: &str) -> Result<(PathBuf, String), String> {
    let (file, path) = match s.split_once('=') {
        Some((file, path)) => (file, path.to_string()),
        None => (s, Path::new(s).file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string()),
    };
    let relative_plain = !path.is_empty()
        && !path.starts_with('/')
        && !path.contains('\\')
        && path.split('/').all(|part| !part.is_empty() && part != "." && part != "..");
    if file.is_empty() || !relative_plain {
        return Err(format!("{s:?}: not LIB.so or LIB.so=PATH with PATH a relative path inside binaries/<platform>/"));
    }
    Ok((PathBuf::from(file), path))
}

impl PackageArgs {
    fn platform(&self) -> &str {
        match (&self.platform, self.fmi3) {
            (Some(p), _) => p,
            (None, false) => "linux64",
            (None, true) => "x86_64-linux",
        }
    }
}

fn platform_name(s: &str) -> Result<String, String> {
    if s.is_empty() || s.contains(['/', '\\']) || s.contains("..") {
        Err("not a platform folder name (e.g. linux64)".into())
    } else {
        Ok(s.to_string())
    }
}

/// Everything that can go wrong, each with the file it concerns.
#[derive(Debug)]
enum PackageError {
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
            PackageError::MissingFile { what, path } => {
                write!(f, "{what} not found: {}", path.display())
            }
            PackageError::Io { action, path, source } => {
                write!(f, "cannot {action} {}: {source}", path.display())
            }
            PackageError::Invalid { path, reason } => write!(f, "{}: {reason}", path.display()),
            PackageError::Zip { path, source } => {
                write!(f, "cannot write archive {}: {source}", path.display())
            }
        }
    }
}

/// One file to be stored: where it comes from, where it goes in the archive, its mode.
#[derive(Debug)]
struct Entry {
    source: PathBuf,
    /// The bytes to store instead of the file's (the generated FMI 3.0 description).
    bytes: Option<&'static [u8]>,
    archive_path: String,
    unix_mode: u32,
}

/// The names allowed at the top of an FMU folder.
const MODEL_DESCRIPTION: &str = "modelDescription.xml";
const DOCUMENTATION: &str = "documentation";
const RESOURCES: &str = "resources";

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

/// The value of attribute `name` in the start tag `tag` (the text after `<Element`),
/// preceded by white space, in double or single quotes.
fn attribute<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let mut rest = tag;
    while let Some(at) = rest.find(name) {
        let before_ok = rest[..at].ends_with(char::is_whitespace);
        let after = rest[at + name.len()..].trim_start();
        if before_ok {
            if let Some(value) = after.strip_prefix('=') {
                let value = value.trim_start();
                let quote = value.chars().next()?;
                if quote == '"' || quote == '\'' {
                    return value[1..].split(quote).next();
                }
            }
        }
        rest = &rest[at + name.len()..];
    }
    None
}

/// The first start tag `<element ...>` of a document (its text after the name).
fn start_tag<'a>(xml: &'a str, element: &str) -> Option<&'a str> {
    let open = format!("<{element}");
    let mut rest = xml;
    while let Some(i) = rest.find(&open) {
        let after = &rest[i + open.len()..];
        if after.starts_with(|c: char| c.is_whitespace() || c == '>' || c == '/') {
            let end = after.find('>').unwrap_or(after.len());
            return Some(&after[..end]);
        }
        rest = after;
    }
    None
}

fn is_c_identifier(s: &str) -> bool {
    !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.starts_with(|c: char| c.is_ascii_digit())
}

/// The model identifier of an FMI 2.0 Co-Simulation model description: the
/// `modelIdentifier` of `<CoSimulation>` (FMI 2.0 §4.3.1), which every other
/// `modelIdentifier` of the file (a `<ModelExchange>` one) must repeat, since the archive
/// holds one library per platform.
fn model_identifier(path: &Path) -> Result<String, PackageError> {
    let bytes = read("model description", path)?;
    let invalid = |reason: String| PackageError::Invalid {
        path: path.to_path_buf(),
        reason,
    };
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| invalid(format!("model description is not UTF-8 ({e})")))?;
    let root = start_tag(text, "fmiModelDescription")
        .ok_or_else(|| invalid("no <fmiModelDescription> element".into()))?;
    if attribute(root, "fmiVersion") != Some("2.0") {
        return Err(invalid("fmiVersion is not \"2.0\"".into()));
    }
    let cs = start_tag(text, "CoSimulation")
        .ok_or_else(|| invalid("no <CoSimulation> element (a Co-Simulation FMU)".into()))?;
    let id = attribute(cs, "modelIdentifier")
        .ok_or_else(|| invalid("<CoSimulation> has no modelIdentifier attribute".into()))?;
    if !is_c_identifier(id) {
        return Err(invalid(format!("modelIdentifier '{id}' is not a valid C identifier")));
    }
    if let Some(me) = start_tag(text, "ModelExchange") {
        if let Some(other) = attribute(me, "modelIdentifier").filter(|m| *m != id) {
            return Err(invalid(format!(
                "the ModelExchange modelIdentifier '{other}' differs from the CoSimulation one '{id}'"
            )));
        }
    }
    Ok(id.to_string())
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

fn utf8_name(path: &Path, name: std::ffi::OsString) -> Result<String, PackageError> {
    name.into_string().map_err(|_| PackageError::Invalid {
        path: path.to_path_buf(),
        reason: "file name is not UTF-8".into(),
    })
}

/// Every regular file under `dir`, as (path on disk, path relative to `dir` with '/'),
/// sorted by relative path so that the archive order does not depend on the file system.
fn walk(dir: &Path) -> Result<Vec<(PathBuf, String)>, PackageError> {
    let mut found = Vec::new();
    let mut pending = vec![(dir.to_path_buf(), String::new())];
    let list_error = |folder: &Path, e: io::Error| PackageError::Io {
        action: "list folder".into(),
        path: folder.to_path_buf(),
        source: e,
    };
    while let Some((folder, prefix)) = pending.pop() {
        for item in fs::read_dir(&folder).map_err(|e| list_error(&folder, e))? {
            let item = item.map_err(|e| list_error(&folder, e))?;
            let path = item.path();
            let name = utf8_name(&path, item.file_name())?;
            let relative = if prefix.is_empty() { name } else { format!("{prefix}/{name}") };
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
    let dir = &args.fmu_dir;
    match fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => {
            return Err(PackageError::Invalid {
                path: dir.clone(),
                reason: "--fmu-dir is not a folder".into(),
            })
        }
        Err(_) => {
            return Err(PackageError::MissingFile {
                what: "FMU folder (--fmu-dir)",
                path: dir.clone(),
            })
        }
    }
    // Nothing in the folder is left out silently.
    let listing = fs::read_dir(dir).map_err(|e| PackageError::Io {
        action: "list folder".into(),
        path: dir.clone(),
        source: e,
    })?;
    let mut unexpected = Vec::new();
    for item in listing {
        let item = item.map_err(|e| PackageError::Io {
            action: "list folder".into(),
            path: dir.clone(),
            source: e,
        })?;
        let name = utf8_name(&item.path(), item.file_name())?;
        if ![MODEL_DESCRIPTION, DOCUMENTATION, RESOURCES].contains(&name.as_str()) {
            unexpected.push(name);
        }
    }
    if !unexpected.is_empty() {
        unexpected.sort();
        return Err(PackageError::Invalid {
            path: dir.clone(),
            reason: format!(
                "unexpected entries {unexpected:?}: an FMU folder holds only {MODEL_DESCRIPTION}, {DOCUMENTATION}/ and {RESOURCES}/"
            ),
        });
    }

    let model_description = dir.join(MODEL_DESCRIPTION);
    require_file("model description", &model_description)?;
    let id = model_identifier(&model_description)?;
    let folder_name = dir
        .canonicalize()
        .ok()
        .and_then(|p| p.file_name().and_then(|n| n.to_str()).map(str::to_string))
        .unwrap_or_default();
    if id != folder_name {
        return Err(PackageError::Invalid {
            path: model_description,
            reason: format!(
                "the CoSimulation modelIdentifier '{id}' differs from the folder name '{folder_name}' (they must be equal: \
                 the archive stores the library as binaries/{}/{id}.so)",
                args.platform()
            ),
        });
    }
    require_file("library", &args.library)?;
    check_library(&args.library)?;

    let generated = if args.fmi3 {
        let found = dynamic_stall::models::FMI3_DESCRIPTIONS
            .iter()
            .find(|d| d.base.model_identifier == id)
            .ok_or_else(|| PackageError::Invalid {
                path: model_description.clone(),
                reason: format!("this build of the library has no FMI 3.0 description of {id}; rebuild it"),
            })?;
        Some(found.model_description_xml.as_bytes())
    } else {
        None
    };
    let mut entries = vec![
        Entry {
            source: model_description,
            bytes: generated,
            archive_path: MODEL_DESCRIPTION.into(),
            unix_mode: 0o644,
        },
        Entry {
            source: args.library.clone(),
            bytes: None,
            archive_path: format!("binaries/{}/{id}.so", args.platform()),
            unix_mode: 0o755,
        },
    ];
    for (file, path) in &args.dependency {
        require_file("dependency library", file)?;
        check_library(file)?;
        let archive_path = format!("binaries/{}/{path}", args.platform());
        if entries.iter().any(|e| e.archive_path == archive_path) {
            return Err(PackageError::Invalid {
                path: file.clone(),
                reason: format!("{archive_path} is in the archive already"),
            });
        }
        entries.push(Entry { source: file.clone(), bytes: None, archive_path, unix_mode: 0o755 });
    }
    for folder in [DOCUMENTATION, RESOURCES] {
        let path = dir.join(folder);
        match fs::metadata(&path) {
            Ok(m) if m.is_dir() => {}
            Ok(_) => {
                return Err(PackageError::Invalid {
                    path,
                    reason: format!("{folder} is not a folder"),
                })
            }
            Err(_) => continue,
        }
        let files = walk(&path)?;
        if folder == DOCUMENTATION && !files.iter().any(|(_, rel)| rel == "index.html") {
            return Err(PackageError::MissingFile {
                what: "documentation entry point (FMI 2.0 §2.3)",
                path: path.join("index.html"),
            });
        }
        for (source, relative) in files {
            entries.push(Entry {
                source,
                bytes: None,
                archive_path: format!("{folder}/{relative}"),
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
            let data = match entry.bytes {
                Some(b) => b.to_vec(),
                None => read("file", &entry.source)?,
            };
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

fn main() -> ExitCode {
    let args: PackageArgs = cli::parse();
    let written = plan(&args).and_then(|entries| Ok((write_archive(&entries, &args.out)?, entries)));
    match written {
        Ok((size, entries)) => {
            eprintln!(
                "package-fmu: wrote {} ({} files, {} bytes)",
                args.out.display(),
                entries.len(),
                size
            );
            for entry in &entries {
                eprintln!("  {}", entry.archive_path);
            }
            ExitCode::SUCCESS
        }
        Err(e) => cli::run_failed(format!("package-fmu: {e}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first bytes of an ELF shared object (e_type = ET_DYN at offset 16): enough for
    /// `check_library`.
    fn fake_library(dir: &Path) -> PathBuf {
        let mut bytes = b"\x7fELF\x02\x01\x01\0\0\0\0\0\0\0\0\0".to_vec();
        bytes.extend_from_slice(&3u16.to_le_bytes());
        bytes.extend_from_slice(b"rest of the library");
        let path = dir.join("libfake.so");
        fs::write(&path, bytes).unwrap();
        path
    }

    fn model_description(id: &str) -> String {
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription\n  fmiVersion=\"2.0\"\n  modelName=\"{id}\"\n  \
             guid=\"{{0}}\">\n  <CoSimulation\n    modelIdentifier=\"{id}\"\n    canHandleVariableCommunicationStepSize=\"true\"/>\n\
             </fmiModelDescription>\n"
        )
    }

    /// An FMU folder `<root>/<folder>/` whose model description names `id`, with
    /// documentation (index.html, a figure, a subfolder) and a resources tree.
    fn fmu_folder(root: &Path, folder: &str, id: &str) -> PathBuf {
        let dir = root.join(folder);
        fs::create_dir_all(dir.join("documentation/figures")).unwrap();
        fs::create_dir_all(dir.join("resources/tables")).unwrap();
        fs::write(dir.join("modelDescription.xml"), model_description(id)).unwrap();
        fs::write(dir.join("documentation/index.html"), "<html></html>").unwrap();
        fs::write(dir.join("documentation/b.png"), [1u8, 2, 3]).unwrap();
        fs::write(dir.join("documentation/a.png"), [4u8, 5]).unwrap();
        fs::write(dir.join("documentation/figures/c.svg"), "<svg/>").unwrap();
        fs::write(dir.join("resources/z.csv"), "1,2\n").unwrap();
        fs::write(dir.join("resources/tables/a.csv"), "3,4\n").unwrap();
        dir
    }

    fn args(dir: &Path, library: &Path, out: &Path) -> PackageArgs {
        PackageArgs::try_parse_from([
            "package-fmu".as_ref(),
            "--fmu-dir".as_ref(),
            dir.as_os_str(),
            "--library".as_ref(),
            library.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ])
        .unwrap()
    }

    fn archive_names(path: &Path) -> Vec<String> {
        let archive = zip::ZipArchive::new(fs::File::open(path).unwrap()).unwrap();
        archive.file_names().map(str::to_string).collect::<Vec<_>>()
    }

    /// Truth: FMI 2.0 §2.3 — the library is binaries/<platform>/<modelIdentifier>.so, so a
    /// model description whose modelIdentifier is not the folder name is refused, naming both.
    #[test]
    fn refuses_identifier_that_differs_from_the_folder() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = fmu_folder(tmp.path(), "DynamicStall", "AirfoilSection");
        let library = fake_library(tmp.path());
        let out = tmp.path().join("out.fmu");
        let e = plan(&args(&dir, &library, &out)).unwrap_err().to_string();
        assert!(e.contains("'AirfoilSection'") && e.contains("'DynamicStall'"), "{e}");
        assert!(!out.exists());
    }

    /// Truth: FMI 2.0 §2.3 layout — modelDescription.xml at the top, the library under
    /// binaries/linux64/<ID>.so, documentation/ and resources/ trees as in the folder; the
    /// order is fixed by this tool (description, binary, documentation, resources, each tree
    /// sorted by path); the stored bytes are the files' bytes.
    #[test]
    fn archive_listing_and_contents() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = fmu_folder(tmp.path(), "Demo_1", "Demo_1");
        let library = fake_library(tmp.path());
        let out = tmp.path().join("fmu/Demo_1.fmu");
        let a = args(&dir, &library, &out);
        let entries = plan(&a).unwrap();
        write_archive(&entries, &out).unwrap();
        assert_eq!(
            archive_names(&out),
            [
                "modelDescription.xml",
                "binaries/linux64/Demo_1.so",
                "documentation/a.png",
                "documentation/b.png",
                "documentation/figures/c.svg",
                "documentation/index.html",
                "resources/tables/a.csv",
                "resources/z.csv",
            ]
        );
        let mut archive = zip::ZipArchive::new(fs::File::open(&out).unwrap()).unwrap();
        for (name, source) in [
            ("binaries/linux64/Demo_1.so", library.clone()),
            ("modelDescription.xml", dir.join("modelDescription.xml")),
            ("resources/tables/a.csv", dir.join("resources/tables/a.csv")),
        ] {
            let mut stored = Vec::new();
            io::Read::read_to_end(&mut archive.by_name(name).unwrap(), &mut stored).unwrap();
            assert_eq!(stored, fs::read(source).unwrap(), "{name}");
        }
        assert!(!tmp.path().join("fmu/Demo_1.fmu.partial").exists());
    }

    /// Truth: FMI 2.0 §2.3 / FMI 3.0 §2.5.1 — binaries/<platform>/ may hold further files the
    /// library needs: each --dependency is stored there under its PATH, after the library;
    /// a PATH that leaves the folder, or a second file at one archive path, is refused.
    #[test]
    fn dependencies_go_beside_the_library() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = fmu_folder(tmp.path(), "Demo_1", "Demo_1");
        let library = fake_library(tmp.path());
        let out = tmp.path().join("Demo_1.fmu");
        let lib = library.to_str().unwrap();
        let with = |deps: &[String]| {
            let mut argv: Vec<String> = ["package-fmu", "--fmu-dir", dir.to_str().unwrap(), "--library", lib]
                .iter()
                .map(|s| s.to_string())
                .collect();
            argv.extend(["--out".into(), out.to_str().unwrap().into()]);
            for d in deps {
                argv.extend(["--dependency".into(), d.clone()]);
            }
            PackageArgs::try_parse_from(argv)
        };
        let a = with(&[lib.to_string(), format!("{lib}=glibc-hwcaps/x86-64-v3/libfake.so")]).unwrap();
        write_archive(&plan(&a).unwrap(), &out).unwrap();
        let names = archive_names(&out);
        assert_eq!(
            &names[..4],
            [
                "modelDescription.xml",
                "binaries/linux64/Demo_1.so",
                "binaries/linux64/libfake.so",
                "binaries/linux64/glibc-hwcaps/x86-64-v3/libfake.so"
            ]
        );
        for bad in [format!("{lib}=../x.so"), format!("{lib}=/abs.so"), format!("{lib}=a//b.so"), format!("{lib}=")] {
            assert!(with(std::slice::from_ref(&bad)).is_err(), "{bad} was accepted");
        }
        let twice = with(&[lib.to_string(), lib.to_string()]).unwrap();
        let e = match plan(&twice) {
            Ok(_) => panic!("a second libfake.so was accepted"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("binaries/linux64/libfake.so is in the archive already"), "{e}");
    }

    /// Truth: the same inputs written twice (and from a copy of the folder, whose files
    /// have other timestamps) give the same bytes.
    #[test]
    fn two_runs_give_the_same_bytes() {
        let tmp = tempfile::tempdir().unwrap();
        let library = fake_library(tmp.path());
        let first = fmu_folder(&tmp.path().join("one"), "Same", "Same");
        let out1 = tmp.path().join("1.fmu");
        write_archive(&plan(&args(&first, &library, &out1)).unwrap(), &out1).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1100));
        let second = fmu_folder(&tmp.path().join("two"), "Same", "Same");
        let out2 = tmp.path().join("2.fmu");
        write_archive(&plan(&args(&second, &library, &out2)).unwrap(), &out2).unwrap();
        let out3 = tmp.path().join("3.fmu");
        write_archive(&plan(&args(&first, &library, &out3)).unwrap(), &out3).unwrap();
        let bytes = fs::read(&out1).unwrap();
        assert_eq!(bytes, fs::read(&out2).unwrap());
        assert_eq!(bytes, fs::read(&out3).unwrap());
    }

    /// Truth: FMI 2.0 §2.3 — documentation/index.html is the documentation's entry point;
    /// a stray file in the folder would not be packaged, so it is refused.
    #[test]
    fn refuses_missing_index_and_stray_files() {
        let tmp = tempfile::tempdir().unwrap();
        let library = fake_library(tmp.path());
        let out = tmp.path().join("x.fmu");
        let dir = fmu_folder(tmp.path(), "NoIndex", "NoIndex");
        fs::remove_file(dir.join("documentation/index.html")).unwrap();
        let e = plan(&args(&dir, &library, &out)).unwrap_err().to_string();
        assert!(e.contains("index.html"), "{e}");
        let dir = fmu_folder(tmp.path(), "Stray", "Stray");
        fs::write(dir.join("notes.txt"), "x").unwrap();
        let e = plan(&args(&dir, &library, &out)).unwrap_err().to_string();
        assert!(e.contains("notes.txt"), "{e}");
    }

    /// Truth: the repository's own FMU folders name their folder as modelIdentifier.
    #[test]
    fn repository_folders_have_matching_identifiers() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../modelDescription");
        let mut n = 0;
        for item in fs::read_dir(&root).unwrap() {
            let dir = item.unwrap().path();
            if dir.join(MODEL_DESCRIPTION).is_file() {
                let id = model_identifier(&dir.join(MODEL_DESCRIPTION)).unwrap();
                assert_eq!(dir.file_name().unwrap().to_str(), Some(id.as_str()));
                n += 1;
            }
        }
        assert!(n >= 2, "{n} FMU folders under {}", root.display());
    }

    #[test]
    fn attributes_and_identifiers() {
        let tag = start_tag("<a><CoSimulationX/><CoSimulation\n  modelIdentifier = 'X1' >", "CoSimulation").unwrap();
        assert_eq!(attribute(tag, "modelIdentifier"), Some("X1"));
        assert_eq!(attribute(" xmodelIdentifier=\"no\"", "modelIdentifier"), None);
        assert!(is_c_identifier("Dynamic_Stall2") && !is_c_identifier("2a") && !is_c_identifier("a-b"));
        assert_eq!(platform_name("linux64"), Ok("linux64".into()));
        assert!(platform_name("../x").is_err() && platform_name("").is_err());
    }
}
