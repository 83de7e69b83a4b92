//! Reading input files safely: regular files only, a size limit checked before reading, UTF-8
//! errors located, and a first-token check so that a file that is not a model (or a study) is
//! refused without echoing any of its contents.

use std::io::Read as _;
use std::path::Path;

use crate::error::ModelError;

/// Largest model or study file read, in bytes (64 MiB: the shipped ones are a few kB; a larger
/// file is almost certainly the wrong file). Tables read by `merge` have their own limit.
pub const MAX_MODEL_BYTES: u64 = 64 << 20;

/// Largest table (`results.csv` of a shard, `shard.json`) read by `merge`, in bytes (16 GiB).
pub const MAX_TABLE_BYTES: u64 = 16 << 30;

fn io(path: &Path, message: String) -> ModelError {
    ModelError::Io { path: path.to_path_buf(), source: std::io::Error::other(message) }
}

/// Reads `path` as UTF-8 text of at most `limit` bytes. Devices, FIFOs, sockets and folders
/// are refused before anything is read (a FIFO would block, a device never end).
pub fn read_text(path: &Path, limit: u64) -> Result<String, ModelError> {
    let meta = std::fs::metadata(path).map_err(|source| ModelError::Io { path: path.to_path_buf(), source })?;
    if !meta.is_file() {
        let what = if meta.is_dir() { "a folder" } else { "not a regular file (a device, FIFO or socket)" };
        return Err(io(path, format!("is {what}; give the path of a file")));
    }
    if meta.len() > limit {
        return Err(io(
            path,
            format!("is {} bytes, more than the limit of {limit} bytes; is it the right file?", meta.len()),
        ));
    }
    let file = std::fs::File::open(path).map_err(|source| ModelError::Io { path: path.to_path_buf(), source })?;
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // The file may grow between the check and the read: read at most one byte past the limit.
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|source| ModelError::Io { path: path.to_path_buf(), source })?;
    if bytes.len() as u64 > limit {
        return Err(io(path, format!("grew past the limit of {limit} bytes while being read")));
    }
    String::from_utf8(bytes).map_err(|e| {
        let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = valid.iter().filter(|&&b| b == b'\n').count() + 1;
        let column = valid.iter().rev().take_while(|&&b| b != b'\n').count() + 1;
        ModelError::Parse {
            path: path.display().to_string(),
            line,
            column,
            message: "the file is not valid UTF-8 text; save it as UTF-8".into(),
        }
    })
}

/// Checks that `text` starts (after whitespace and comments) with `Name(`, where `Name` is
/// `expected` (`Model`, `Study`); otherwise the file is refused without quoting it (RON's
/// unnamed `(` is refused too: the parser's errors would quote another file's field names).
pub fn check_start(text: &str, expected: &str, path: &str) -> Result<(), ModelError> {
    let (mut rest, mut line, mut column) = (text, 1, 1);
    loop {
        let skipped = if let Some(r) = rest.strip_prefix("//") {
            r.find('\n').map_or("", |i| &r[i..])
        } else if let Some(r) = rest.strip_prefix("/*") {
            r.find("*/").map_or("", |i| &r[i + 2..])
        } else {
            rest.trim_start()
        };
        if skipped.len() == rest.len() {
            break;
        }
        for c in rest[..rest.len() - skipped.len()].chars() {
            if c == '\n' {
                line += 1;
                column = 1;
            } else {
                column += 1;
            }
        }
        rest = skipped;
    }
    if rest.strip_prefix(expected).is_some_and(|body| body.trim_start().starts_with('(')) {
        return Ok(());
    }
    Err(ModelError::Parse {
        path: path.to_string(),
        line,
        column,
        message: format!(
            "this does not look like a {} file: it must start with `{expected}(` (after comments); check the path",
            expected.to_lowercase()
        ),
    })
}

/// Maps a RON error message to a user message: internal type names and developer hints are
/// replaced by what to change in the file.
pub fn user_message(code: &ron::Error) -> String {
    match code {
        ron::Error::ExceededRecursionLimit => {
            "the file nests too deeply (more than 128 levels of brackets); flatten it".into()
        }
        // serde names the untagged type only: say what a value may be.
        other if other.to_string().contains("untagged enum ValueSpec") => {
            "expected a value: a number (`2e11`) or an expression in quotes (`\"2 * E0\"`)".into()
        }
        other => other.to_string().replace("enum ", "").replace("struct ", ""),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_token_must_be_the_expected_struct() {
        assert!(check_start("// c\n/* x */ Model(", "Model", "m").is_ok());
        assert!(check_start("(SECRET_TOKEN: 1)", "Model", "m").is_err(), "an unnamed ( could be any file");
        let e = check_start("\n\nroot:x:0:0:secret", "Model", "m").unwrap_err().to_string();
        assert!(e.starts_with("m:3:1:") && !e.contains("root") && !e.contains("secret"), "{e}");
        assert!(check_start("Study (", "Study", "s").is_ok());
    }
}
