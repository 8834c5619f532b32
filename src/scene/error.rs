//! The scene error: one line, `<file>:<line>:<col>: <key path>: <message>`.

use std::fmt;
use std::path::{Path, PathBuf};

/// A 1-based line and column (the column counts characters, not bytes).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Pos {
    pub line: u32,
    pub column: u32,
}

/// What kind of problem a [`SceneError`] reports.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ErrorKind {
    /// The scene file could not be read.
    Io,
    /// Not valid TOML.
    Syntax,
    /// A key the format does not have.
    UnknownKey,
    /// A required key left out.
    MissingKey,
    /// A value of the wrong TOML type, or an unknown string value.
    WrongType,
    /// A value out of its range (NaN and infinities included).
    Range,
    /// Keys that contradict each other (both `mesh` and `gltf`, ...).
    Conflict,
    /// A name that no texture or material has, or one given twice.
    Reference,
    /// A file the scene names that does not exist.
    FileNotFound,
    /// A value the renderer does not support (an image format, ...).
    Unsupported,
    /// Beyond what the device can do (`check_limits`).
    DeviceLimit,
    /// A problem found later in a file the scene names (decoding, glTF).
    Asset,
}

/// A scene problem, displayed as one line that names the file, the position
/// (where the key is in the file, or its table when it was left out) and the key.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneError {
    /// The scene file.
    pub file: PathBuf,
    /// Where the key (or its enclosing table) was written; `None` when neither
    /// is in the file (or the file could not be read).
    pub pos: Option<Pos>,
    /// The key path, e.g. `materials[1].shininess`; empty when there is none.
    pub key: String,
    pub kind: ErrorKind,
    /// What is wrong, without the location.
    pub message: String,
}

impl SceneError {
    pub fn at(
        file: &Path,
        pos: Option<Pos>,
        key: &str,
        kind: ErrorKind,
        message: impl Into<String>,
    ) -> SceneError {
        SceneError {
            file: file.to_path_buf(),
            pos,
            key: key.to_string(),
            kind,
            message: one_line(&message.into()),
        }
    }
}

/// The longest message kept; a longer one (a huge name echoed back) is cut there.
pub const MAX_MESSAGE_CHARS: usize = 400;

/// Messages from other crates may span lines; the error is always one line, and at most
/// [`MAX_MESSAGE_CHARS`] characters of message (then how much was cut).
fn one_line(s: &str) -> String {
    if let Some((cut, _)) = s.char_indices().nth(MAX_MESSAGE_CHARS) {
        let rest = s.len() - cut;
        return format!("{}... ({rest} more bytes)", one_line(&s[..cut]));
    }
    let mut out = String::with_capacity(s.len());
    for (i, part) in s
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .enumerate()
    {
        if i > 0 {
            out.push_str("; ");
        }
        out.push_str(part);
    }
    out
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(p) = self.pos {
            write!(f, ":{}:{}", p.line, p.column)?;
        }
        if !self.key.is_empty() {
            write!(f, ": {}", self.key)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for SceneError {}
