//! The resource location of fmi2Instantiate, a URI, to a local path.

use std::path::PathBuf;

/// `file:///a/b`, `file:/a/b`, `file://localhost/a/b` (and percent escapes such as `%20`)
/// to `/a/b`. Other schemes and hosts are refused with a message.
pub fn file_uri_to_path(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file:")
        .ok_or_else(|| format!("resource location {uri:?} is not a file: URI"))?;
    let path = if let Some(r) = rest.strip_prefix("//") {
        // authority: empty or localhost
        let (host, p) = match r.find('/') {
            Some(k) => (&r[..k], &r[k..]),
            None => (r, ""),
        };
        if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
            return Err(format!(
                "resource location {uri:?} names host {host:?}; only local files can be read"
            ));
        }
        p
    } else {
        rest
    };
    if !path.starts_with('/') {
        return Err(format!("resource location {uri:?} is not an absolute path"));
    }
    Ok(PathBuf::from(percent_decode(path)?))
}

fn percent_decode(s: &str) -> Result<String, String> {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut k = 0;
    while k < b.len() {
        if b[k] == b'%' {
            let hex = s
                .get(k + 1..k + 3)
                // two hex digits (from_str_radix alone would take a sign, "%+4")
                .filter(|h| h.bytes().all(|c| c.is_ascii_hexdigit()))
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("bad percent escape in {s:?}"))?;
            out.push(hex);
            k += 3;
        } else {
            out.push(b[k]);
            k += 1;
        }
    }
    String::from_utf8(out).map_err(|_| format!("resource location {s:?} is not UTF-8"))
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn file_uris() {
        let p = |s| file_uri_to_path(s).unwrap();
        assert_eq!(
            p("file:///tmp/x/resources"),
            PathBuf::from("/tmp/x/resources")
        );
        assert_eq!(
            p("file:/tmp/x/resources/"),
            PathBuf::from("/tmp/x/resources/")
        );
        assert_eq!(p("file://localhost/tmp/a%20b"), PathBuf::from("/tmp/a b"));
        assert_eq!(p("file:///tmp/%C3%A9t%C3%A9"), PathBuf::from("/tmp/été"));
        assert!(file_uri_to_path("http://x/y").is_err());
        assert!(file_uri_to_path("file://server/share").is_err());
        assert!(file_uri_to_path("file:///bad%2").is_err());
        assert!(file_uri_to_path("file:///bad%+4").is_err());
        assert!(file_uri_to_path("file:///bad%-1").is_err());
        assert!(file_uri_to_path("file:relative").is_err());
    }
}
