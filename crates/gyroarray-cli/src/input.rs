//! Opening an input file (`-` for stdin).

use crate::Failure;
use anyhow::anyhow;
use std::io::Read;
use std::path::{Path, PathBuf};

/// An opened input: its name for messages, a reader, and its length in bytes when it is a
/// regular file.
pub type Input = (PathBuf, Box<dyn Read>, Option<u64>);

/// Opens `path`, or stdin for `-`.
pub fn open(path: &Path) -> Result<Input, Failure> {
    if path == Path::new("-") {
        return Ok((PathBuf::from("<stdin>"), Box::new(std::io::stdin().lock()), None));
    }
    let f = std::fs::File::open(path).map_err(|e| Failure::input(anyhow!("{}: {e}", path.display())))?;
    let size = f.metadata().ok().filter(|m| m.is_file()).map(|m| m.len());
    Ok((path.to_path_buf(), Box::new(f), size))
}
