//! Reading text files and numbers with errors that name the file and line.

use super::{LoadError, ParseError};
use std::path::Path;

/// Reads a whole file as bytes; missing, unreadable and empty files are errors.
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, LoadError> {
    let bytes =
        std::fs::read(path).map_err(|e| LoadError::new(path, format!("cannot read file: {}", io_reason(&e))))?;
    if bytes.is_empty() {
        return Err(LoadError::new(path, "file is empty"));
    }
    Ok(bytes)
}

/// Reads a text file: binary content (NUL bytes) is an error; other invalid UTF-8 is
/// replaced, since headers of some exporters are Latin-1 while the numbers are ASCII.
pub(crate) fn read_text(path: &Path) -> Result<String, LoadError> {
    let bytes = read_bytes(path)?;
    text_from_bytes(&bytes).map_err(|e| e.in_file(path))
}

pub(crate) fn text_from_bytes(bytes: &[u8]) -> Result<String, ParseError> {
    if bytes.contains(&0) {
        return Err(ParseError::whole("not a text file (contains binary data)"));
    }
    let s = String::from_utf8_lossy(bytes);
    let s = s.strip_prefix('\u{feff}').unwrap_or(&s);
    Ok(s.to_string())
}

fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".to_string(),
        std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
        _ if e.raw_os_error() == Some(21) => "is a directory".to_string(),
        _ => e.to_string(),
    }
}

/// Parses a finite number.
pub(crate) fn finite(tok: &str, line: usize, what: &str) -> Result<f64, ParseError> {
    match tok.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        Ok(_) => Err(ParseError::at(line, format!("{what} must be a finite number, got '{tok}'"))),
        Err(_) => Err(ParseError::at(line, format!("{what}: expected a number, got '{}'", shorten(tok)))),
    }
}

/// Shortens a token for an error message.
pub(crate) fn shorten(tok: &str) -> String {
    if tok.chars().count() > 24 { format!("{}...", tok.chars().take(24).collect::<String>()) } else { tok.to_string() }
}
