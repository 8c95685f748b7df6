//! The output directory of a run (`perimo run`'s `log.out_dir`, `perimo
//! wipe --out`): one process at a time, and a finished run is never
//! overwritten silently.
//!
//! [`OutDir::claim`] creates the directory, takes an exclusive `flock(2)` on
//! its [`LOCK_FILE`] (held for as long as the [`OutDir`] lives, released by
//! the kernel when the process dies however it dies) and refuses
//!
//! - a directory another running process holds ([`Error::OutDirInUse`],
//!   naming that process by the pid it wrote into the lock file), and
//! - a directory that holds the files of an earlier run ([`RUN_FILES`]):
//!   [`Error::OutDirHasRun`], unless `overwrite` is set, in which case those
//!   files are removed first (so no file of the old run is left beside the
//!   new run's).
//!
//! The lock file stays behind (an empty-ish file): removing it on exit
//! would let two processes lock two different files of the same name.

use std::fs::{File, OpenOptions, TryLockError};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use crate::Error;

/// The lock file inside an output directory.
pub const LOCK_FILE: &str = ".perimo.lock";

/// The files of a run: an output directory holding one of them holds a run
/// (finished, or cut short by a crash).
/// A sweep's table ([`crate::sweep::CSV_FILE`]) and its Parquet copy count as one.
pub const RUN_FILES: [&str; 5] = [
    "run.mcap",
    "summary.json",
    "metrics.json",
    "sweep.csv",
    "sweep.parquet",
];

/// An output directory this process holds (see the module docs).
#[derive(Debug)]
pub struct OutDir {
    dir: PathBuf,
    /// The locked file; the lock goes with it.
    _lock: File,
}

impl OutDir {
    /// Creates `dir` if missing and holds it for this process: `who` (e.g.
    /// `perimo run`) is written into the lock file for the process a refusal
    /// names. `how_to_overwrite` completes the refusal of a directory with a
    /// run in it, e.g. `pass --overwrite`.
    pub fn claim(
        dir: &Path,
        overwrite: bool,
        how_to_overwrite: &'static str,
        who: &str,
    ) -> Result<OutDir, Error> {
        std::fs::create_dir_all(dir).map_err(Error::io(dir))?;
        let path = dir.join(LOCK_FILE);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(Error::io(&path))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut text = String::new();
                let _ = file.read_to_string(&mut text);
                let owner = text.trim();
                return Err(Error::OutDirInUse {
                    dir: dir.to_path_buf(),
                    owner: (!owner.is_empty()).then(|| owner.to_owned()),
                });
            }
            Err(TryLockError::Error(e)) => return Err(Error::io(&path)(e)),
        }
        // Ours: say whose it is.
        let note = format!("pid {} ({who})\n", std::process::id());
        file.set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(note.as_bytes()))
            .map_err(Error::io(&path))?;
        let found: Vec<&str> = RUN_FILES
            .iter()
            .copied()
            .filter(|f| dir.join(f).exists())
            .collect();
        if !found.is_empty() {
            if !overwrite {
                return Err(Error::OutDirHasRun {
                    dir: dir.to_path_buf(),
                    found: found.join(", "),
                    how_to_overwrite,
                });
            }
            for f in found {
                let p = dir.join(f);
                std::fs::remove_file(&p).map_err(Error::io(&p))?;
            }
        }
        Ok(OutDir {
            dir: dir.to_path_buf(),
            _lock: file,
        })
    }

    /// The directory.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.dir
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("perimo-outdir-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    /// A held directory is refused (flock locks are per open file, so a
    /// second claim in the same process is refused too), and free again
    /// once the holder is dropped.
    #[test]
    fn a_held_directory_is_refused_naming_the_holder_until_released() {
        let d = scratch("held");
        let first = OutDir::claim(&d, false, "pass --overwrite", "test").unwrap();
        assert_eq!(first.path(), d);
        let e = OutDir::claim(&d, false, "pass --overwrite", "test").unwrap_err();
        match &e {
            Error::OutDirInUse { owner, .. } => assert_eq!(
                owner.as_deref(),
                Some(format!("pid {} (test)", std::process::id()).as_str())
            ),
            other => panic!("{other:?}"),
        }
        assert!(e.is_refusal());
        drop(first);
        OutDir::claim(&d, false, "pass --overwrite", "test").unwrap();
        std::fs::remove_dir_all(&d).unwrap();
    }

    /// A directory with a run in it is refused, naming the files and the
    /// way to overwrite; with `overwrite` the old run's files are removed.
    #[test]
    fn a_finished_run_is_refused_unless_overwrite() {
        let d = scratch("finished");
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join("summary.json"), "{}").unwrap();
        std::fs::write(d.join("run.mcap"), "x").unwrap();
        std::fs::write(d.join("notes.txt"), "mine").unwrap();
        let e = OutDir::claim(&d, false, "pass --overwrite", "test").unwrap_err();
        let text = e.to_string();
        assert!(
            text.contains("run.mcap, summary.json") && text.contains("pass --overwrite"),
            "{text}"
        );
        assert!(e.is_refusal());
        let held = OutDir::claim(&d, true, "pass --overwrite", "test").unwrap();
        assert!(!d.join("summary.json").exists() && !d.join("run.mcap").exists());
        assert!(d.join("notes.txt").exists());
        drop(held);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
