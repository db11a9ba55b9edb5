//! Output: SVG figures, CSV traces and JSON metrics, always written atomically.
//!
//! Every file synmove writes goes through [`write_atomic`]: the bytes land in a temporary file
//! beside the target, which is then renamed over it, so a crash or an error never leaves a
//! half-written figure or trace behind.

pub mod curves;
pub mod draw;
pub mod figures;
pub mod osim;
pub mod scaling;
pub mod urdf;
pub mod view;

use std::io::Write;
use std::path::{Path, PathBuf};

use plotters::prelude::{DrawingArea, DrawingAreaErrorKind, SVGBackend};

/// A part of an SVG figure that plotters could not draw, with plotters' own error as the
/// source: for the SVG backend a typed `DrawingAreaErrorKind<std::io::Error>` (the backend's
/// I/O error or a font error, a drawing area in use elsewhere, a layout it refuses).
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {part}")]
pub struct RenderError {
    /// What was being drawn: the figure or one of its panels, by its title.
    pub part: String,
    /// plotters' error.
    #[source]
    pub source: DrawingAreaErrorKind<std::io::Error>,
}

impl RenderError {
    /// The error of drawing the figure titled `title`.
    pub(crate) fn figure(title: &str, source: DrawingAreaErrorKind<std::io::Error>) -> Self {
        Self {
            part: format!("the figure `{title}`"),
            source,
        }
    }

    /// The error of drawing the panel titled `title`.
    pub(crate) fn panel(title: &str, source: DrawingAreaErrorKind<std::io::Error>) -> Self {
        Self {
            part: format!("the panel `{title}`"),
            source,
        }
    }
}

/// A drawing area of an SVG figure (the only backend synmove draws on).
pub(crate) type SvgArea<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// Writes `bytes` to `path` atomically: to a temporary file in the same directory first, synced,
/// then renamed over `path`. Missing parent directories are created.
///
/// # Errors
/// Any I/O error, with the path in its message; on error the temporary file is removed and
/// `path` is left as it was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&dir).map_err(|e| annotate(e, &dir))?;
    let file_name = path
        .file_name()
        .ok_or_else(|| std::io::Error::new(std::io::ErrorKind::InvalidInput, "no file name"))
        .map_err(|e| annotate(e, path))?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(file_name);
    tmp_name.push(format!(".tmp{}", std::process::id()));
    let tmp = dir.join(tmp_name);
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(|e| annotate(e, path))
}

/// Makes sure files can be written into `dir` (creating it if need be) by creating and
/// removing a probe file there: called before a run, so that an output that cannot be written
/// is reported before the simulation's work, not after it.
///
/// # Errors
/// The I/O error, with the directory in its message.
pub fn ensure_writable_dir(dir: &Path) -> std::io::Result<()> {
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    std::fs::create_dir_all(dir).map_err(|e| annotate(e, dir))?;
    let probe = dir.join(format!(".synmove-probe{}", std::process::id()));
    std::fs::File::create(&probe).map_err(|e| annotate(e, dir))?;
    std::fs::remove_file(&probe).map_err(|e| annotate(e, dir))
}

fn annotate(e: std::io::Error, path: &Path) -> std::io::Error {
    std::io::Error::new(e.kind(), format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_atomic_replaces_and_leaves_no_temporary() {
        let dir = std::env::temp_dir().join(format!("synmove-atomic-{}", std::process::id()));
        let path = dir.join("sub").join("out.txt");
        write_atomic(&path, b"first").expect("write");
        write_atomic(&path, b"second").expect("overwrite");
        assert_eq!(std::fs::read(&path).expect("read"), b"second");
        let leftovers = std::fs::read_dir(path.parent().expect("parent"))
            .expect("list")
            .filter(|e| e.as_ref().is_ok_and(|e| e.file_name() != "out.txt"))
            .count();
        assert_eq!(leftovers, 0);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn write_atomic_into_a_file_path_fails_cleanly() {
        let dir = std::env::temp_dir().join(format!("synmove-atomic-bad-{}", std::process::id()));
        write_atomic(&dir.join("f"), b"x").expect("write");
        // "f" is a file, so "f/g" cannot be created; the error names the path.
        let err = write_atomic(&dir.join("f").join("g"), b"y").expect_err("must fail");
        assert!(err.to_string().contains("f"), "{err}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
