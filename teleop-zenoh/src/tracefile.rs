//! A process's trace written as it runs (CSV, flushed about once a second), so that a process
//! that is killed leaves its trace up to then, and one restarted into the same run (same session
//! and epoch, recorded beside the trace in `<trace>.run`) appends to it instead of erasing it.
//! Nothing is kept in memory beyond the rows of one flush, so memory stays flat however long
//! the run. Should writing fail on the way, the rows are kept (in memory, as text) and written
//! once it works again, or at [`TraceFile::finish`]; what cannot be written by then is reported.

use anyhow::{Context, Result};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

pub struct TraceFile {
    path: PathBuf,
    run: String,
    out: Option<std::fs::File>,
    /// Whole rows not yet written: written in one `write` each flush, so that a kill leaves no
    /// torn row.
    pending: Vec<u8>,
    rows: usize,
    failed: bool,
    /// The columns, for a retried open.
    header: Vec<String>,
}

const FLUSH_EVERY: usize = 100;

fn first_line(path: &Path) -> Option<String> {
    let f = std::fs::File::open(path).ok()?;
    std::io::BufReader::new(f).lines().next()?.ok()
}

impl TraceFile {
    /// A trace at `path` for the run `session` on `epoch_unix`; nothing is written before the
    /// first row (the columns come with it).
    pub fn new(path: &Path, session: &str, epoch_unix: f64) -> Self {
        Self {
            path: path.into(),
            run: format!("{session} {epoch_unix:.3}"),
            out: None,
            pending: Vec::new(),
            rows: 0,
            failed: false,
            header: Vec::new(),
        }
    }

    fn sidecar(&self) -> PathBuf {
        let mut p = self.path.clone().into_os_string();
        p.push(".run");
        p.into()
    }

    fn open(&mut self, names: &[String]) -> Result<()> {
        let header = names.join(",");
        let same_run = std::fs::read_to_string(self.sidecar()).ok().is_some_and(|r| r.trim() == self.run);
        let append = same_run && first_line(&self.path).is_some_and(|h| h == header);
        let file = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(append)
            .truncate(!append)
            .open(&self.path)
            .with_context(|| format!("opening trace {}", self.path.display()))?;
        let mut out = file;
        if append {
            tracing::warn!(trace = %self.path.display(), "restarted into the same run: appending to its trace");
        } else {
            writeln!(out, "{header}")?;
            std::fs::write(self.sidecar(), format!("{}\n", self.run))
                .with_context(|| format!("writing {}", self.sidecar().display()))?;
        }
        self.out = Some(out);
        Ok(())
    }

    /// Append a row (the columns are written with the first).
    pub fn push(&mut self, names: &[String], row: &[f64]) {
        if self.header.is_empty() {
            self.header = names.to_vec();
        }
        self.append(row);
        if self.rows.is_multiple_of(FLUSH_EVERY) {
            match self.try_flush() {
                Ok(()) => self.failed = false,
                Err(e) if !self.failed => {
                    tracing::error!("{e:#}: keeping the rows and trying again");
                    self.failed = true;
                }
                Err(_) => {}
            }
        }
    }

    fn append(&mut self, row: &[f64]) {
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                self.pending.push(b',');
            }
            // writing to a Vec cannot fail
            let _ = write!(self.pending, "{v:.9}");
        }
        self.pending.push(b'\n');
        self.rows += 1;
    }

    fn try_flush(&mut self) -> Result<()> {
        if self.out.is_none() {
            let header = std::mem::take(&mut self.header);
            let opened = self.open(&header);
            self.header = header;
            opened?;
        }
        if let Some(out) = self.out.as_mut() {
            out.write_all(&self.pending).with_context(|| format!("writing trace {}", self.path.display()))?;
            self.pending.clear();
        }
        Ok(())
    }

    /// Write what is pending (a last try after a failure: what cannot be written is reported).
    pub fn finish(&mut self) {
        if self.rows == 0 {
            return;
        }
        if let Err(e) = self.try_flush() {
            let lost = self.pending.iter().filter(|b| **b == b'\n').count();
            tracing::error!("{e:#}: {lost} rows of trace {} could not be written", self.path.display());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_restart_into_the_same_run_appends_another_run_starts_over() {
        let dir = std::env::temp_dir().join(format!("tracefile-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.csv");
        let names = vec!["t".to_string(), "a".to_string()];
        let mut a = TraceFile::new(&p, "s", 100.0);
        a.push(&names, &[0.0, 1.0]);
        a.finish();
        let mut b = TraceFile::new(&p, "s", 100.0);
        b.push(&names, &[5.0, 2.0]);
        b.finish();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "t,a\n0.000000000,1.000000000\n5.000000000,2.000000000\n");
        let mut c = TraceFile::new(&p, "s", 200.0);
        c.push(&names, &[0.0, 3.0]);
        c.finish();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "t,a\n0.000000000,3.000000000\n");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
