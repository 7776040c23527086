//! `fmuResourceLocation` as FMI 2.0 gives it: a `file://` URI (RFC 3986), possibly
//! percent-escaped, turned into a local directory path.

use std::path::PathBuf;

/// `file:///a%20b/resources/` → `/a b/resources/`. Also takes `file:/a/b` and
/// `file://localhost/a/b`. Anything else (another scheme, a bad escape, a remote host) → None.
pub fn resource_dir_from_uri(uri: &str) -> Option<PathBuf> {
    let rest = uri.strip_prefix("file:")?;
    let path = if let Some(after) = rest.strip_prefix("//") {
        // authority: empty or localhost
        let slash = after.find('/')?;
        let host = &after[..slash];
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return None;
        }
        &after[slash..]
    } else {
        rest
    };
    if !path.starts_with('/') {
        return None;
    }
    let bytes = path.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok().map(PathBuf::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Truth: RFC 8089 file URIs and RFC 3986 percent-encoding.
    #[test]
    fn file_uris() {
        assert_eq!(resource_dir_from_uri("file:///tmp/my%20fmu/resources/"), Some("/tmp/my fmu/resources/".into()));
        assert_eq!(resource_dir_from_uri("file:/tmp/x"), Some("/tmp/x".into()));
        assert_eq!(resource_dir_from_uri("file://localhost/tmp/x%25y"), Some("/tmp/x%y".into()));
        assert_eq!(resource_dir_from_uri("file:///tmp/a b"), Some("/tmp/a b".into()));
        assert_eq!(resource_dir_from_uri("http://host/x"), None);
        assert_eq!(resource_dir_from_uri("file://server/share"), None);
        assert_eq!(resource_dir_from_uri("file:///bad%zz"), None);
        assert_eq!(resource_dir_from_uri("file:///trunc%2"), None);
    }
}
