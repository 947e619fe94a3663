//! Checks of a run's results folder before any work: what `-o` names, and that the run
//! replaces neither one of its inputs nor a file that is not a file of an earlier run.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::{files, Job};

/// The results folder `-o` names: a symlink to a folder is followed (the link stays), and a
/// path that is something other than a folder is refused.
pub fn results_dir(p: &Path) -> anyhow::Result<PathBuf> {
    match std::fs::symlink_metadata(p) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(p.to_path_buf()),
        Err(e) => Err(e).with_context(|| format!("looking at {}", p.display())),
        Ok(m) if m.is_dir() => Ok(p.to_path_buf()),
        Ok(m) if m.file_type().is_symlink() && p.is_dir() => {
            std::fs::canonicalize(p).with_context(|| format!("following the link {}", p.display()))
        }
        Ok(_) => anyhow::bail!(
            "{} exists and is not a folder; `run -o` names a results folder",
            p.display()
        ),
    }
}

/// Refuses a run that would replace an input (a log or the vehicle file that is a file of the
/// previous run in DIR) or a file of the user's (one with the name of a file this run writes),
/// now rather than after the work.
pub fn check_folder(
    job: &Job,
    shown: &Path,
    dest: &Path,
    previous: &BTreeSet<PathBuf>,
) -> anyhow::Result<()> {
    if let Ok(real_dest) = std::fs::canonicalize(dest) {
        for p in job.inputs.iter().chain(&job.vehicle_path) {
            let real = std::fs::canonicalize(p).unwrap_or_else(|_| p.clone());
            if let Ok(rel) = real.strip_prefix(&real_dest) {
                if previous.contains(rel) {
                    anyhow::bail!(
                        "refusing to run on {}: it is a file of the previous run in {}, which \
                         this run replaces; copy it elsewhere first",
                        p.display(),
                        shown.display()
                    );
                }
            }
        }
    }
    for name in files::FIXED {
        let p = dest.join(name);
        if !previous.contains(Path::new(name)) && std::fs::symlink_metadata(&p).is_ok() {
            anyhow::bail!(
                "{} is not a file of an earlier drivecycle run (no run.json lists it), and this \
                 run writes a file of that name; move it or choose another output folder",
                p.display()
            );
        }
    }
    Ok(())
}
