//! The ingest job's outputs by drivecycle-output's rules (feature `output`): `-` is stdout,
//! devices and FIFOs are written through, every other file whole or not at all, and a trace's
//! files (the trace, its report, its segments) all or none.

use std::path::Path;

use anyhow::Context;
use drivecycle_ingest::{TracePoint, TraceSink};
use drivecycle_output::{commit_all, prepare_bytes, Pending, Spool};
use drivecycle_trace::{Columns, TraceWriter};

use super::{FileBytes, Outputs, TraceBody, TraceFiles};

/// [`Outputs`] that put the files in place on disk (or stdout), as `drivecycle ingest` does.
pub struct Files;

impl Outputs for Files {
    type Spool = Spooled;

    fn is_stdout(&self, path: &Path) -> bool {
        drivecycle_output::is_stdout(path)
    }

    fn is_stream(&self, path: &Path) -> bool {
        drivecycle_output::is_stream(path)
    }

    fn spool(&self, near: &Path) -> Spooled {
        Spooled::new(near)
    }

    /// Writes a trace, its report and its segments: all of them or none.
    fn put(&mut self, files: TraceFiles<Spooled>) -> anyhow::Result<()> {
        let bytes = |f: &FileBytes| prepare_bytes(&f.path, &f.bytes);
        let first = match files.body {
            TraceBody::Bytes(b) => prepare_bytes(&files.path, &b)?,
            TraceBody::Spooled(s) => s.into_pending(&files.path)?,
        };
        let mut pending = vec![first];
        if let Some(r) = &files.report {
            pending.push(bytes(r)?);
        }
        for seg in &files.segments {
            pending.push(bytes(seg)?);
        }
        commit_all(pending)
    }

    fn stops(&self, e: &anyhow::Error) -> bool {
        drivecycle_output::is_broken_pipe(e)
    }
}

/// A trace CSV being written sample by sample into a [`Spool`]; the first write error stops it
/// and is kept for when the trace is put in place.
pub struct Spooled {
    state: anyhow::Result<TraceWriter<Spool>>,
}

impl Spooled {
    /// A spool in the folder of `near`, so that the trace is renamed into place.
    pub fn new(near: &Path) -> Spooled {
        // Every column of the schema, as `Trace::write_csv` writes.
        let state = Spool::new(near).and_then(|s| {
            TraceWriter::new(s, Columns::ALL).context("writing a temporary trace file")
        });
        Spooled { state }
    }

    /// The trace, written, to be put at `to`.
    pub fn into_pending(self, to: &Path) -> anyhow::Result<Pending> {
        let spool = self
            .state?
            .finish()
            .with_context(|| format!("writing {}", to.display()))?;
        spool.into_pending(to)
    }
}

impl TraceSink for Spooled {
    fn point(&mut self, p: TracePoint) {
        if let Ok(w) = &mut self.state {
            if let Err(e) = w.write(&p) {
                self.state = Err(anyhow::Error::new(e).context("writing a trace sample"));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A spooled trace and its report land together; the trace reads back sample for sample.
    #[test]
    fn a_spooled_trace_and_its_report_are_put_in_place() {
        let dir = tempfile::tempdir().unwrap();
        let (trace, report) = (dir.path().join("t.csv"), dir.path().join("t.report.json"));
        let mut files = Files;
        let mut s = files.spool(&trace);
        s.point(TracePoint::new(0.0, 0.0));
        s.point(TracePoint::new(1.0, 2.5));
        files
            .put(TraceFiles {
                path: trace.clone(),
                body: TraceBody::Spooled(s),
                report: Some(FileBytes {
                    path: report.clone(),
                    bytes: b"{}\n".to_vec(),
                }),
                segments: Vec::new(),
            })
            .unwrap();
        assert_eq!(std::fs::read(&report).unwrap(), b"{}\n");
        let back = drivecycle_trace::read_path(&trace).unwrap();
        let speeds: Vec<f64> = back[0].points.iter().map(|p| p.speed_mps).collect();
        assert_eq!(speeds, [0.0, 2.5]);
        // Only the two files: no temporary file left beside them.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }
}
