//! A process's trace written as it runs (CSV), from a writer thread: the loop thread hands each
//! row over a bounded queue and never waits on the disk. A row the queue has no room for is
//! dropped and counted ([`TraceFile::dropped`], the report's `timing.trace_rows_dropped`), not
//! waited for. The writer formats the rows and writes them about every 50 ms, so that a process
//! that is killed leaves its trace up to then, and one restarted into the same run (same session
//! and epoch, recorded beside the trace in `<trace>.run`) appends to it instead of erasing it.
//! Memory stays flat however long the run: the queue's rows, and their buffers come back to the
//! loop thread for reuse. Should writing fail on the way, the rows are kept (in memory, as text)
//! and written once it works again, or at [`TraceFile::finish`]; what cannot be written by then
//! is reported.

use anyhow::{Context, Result};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, SyncSender, TrySendError};
use std::time::{Duration, Instant};

/// Rows the queue holds: 4 s at 1 kHz.
pub const QUEUE_ROWS: usize = 4096;
/// How often the writer writes what it has formatted.
const WRITE_EVERY: Duration = Duration::from_millis(50);

enum Msg {
    Header(Vec<String>),
    Row(Vec<f64>),
}

pub struct TraceFile {
    tx: Option<SyncSender<Msg>>,
    /// Row buffers the writer is done with.
    free: Receiver<Vec<f64>>,
    writer: Option<std::thread::JoinHandle<()>>,
    header_sent: bool,
    dropped: u64,
}

impl TraceFile {
    /// A trace at `path` for the run `session` on `epoch_unix`; nothing is written before the
    /// first row (the columns come with it).
    pub fn new(path: &Path, session: &str, epoch_unix: f64) -> Self {
        Self::with_queue(path, session, epoch_unix, QUEUE_ROWS)
    }

    /// The same with a queue of `rows` rows.
    pub fn with_queue(path: &Path, session: &str, epoch_unix: f64, rows: usize) -> Self {
        let (tx, rx) = mpsc::sync_channel(rows);
        let (free_tx, free) = mpsc::channel();
        let mut w = Writer {
            path: path.into(),
            run: format!("{session} {epoch_unix:.3}"),
            out: None,
            pending: Vec::new(),
            failed: false,
            header: Vec::new(),
        };
        let writer = std::thread::Builder::new()
            .name("trace-writer".into())
            .spawn(move || w.run(&rx, &free_tx))
            .map_err(|e| tracing::error!("no trace writer thread ({e}): the trace is not written"))
            .ok();
        Self { tx: writer.is_some().then_some(tx), free, writer, header_sent: false, dropped: 0 }
    }

    /// Hand a row to the writer (the columns go with the first); never waits. A row the queue
    /// has no room for is dropped and counted.
    pub fn push(&mut self, names: &[String], row: &[f64]) {
        let Some(tx) = &self.tx else {
            self.dropped += 1;
            return;
        };
        if !self.header_sent {
            self.header_sent = tx.send(Msg::Header(names.to_vec())).is_ok();
        }
        let mut buf = self.free.try_recv().unwrap_or_else(|_| Vec::with_capacity(row.len()));
        buf.clear();
        buf.extend_from_slice(row);
        match tx.try_send(Msg::Row(buf)) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                self.dropped += 1;
                if self.dropped.is_power_of_two() {
                    tracing::warn!(dropped = self.dropped, "trace writer behind: rows dropped");
                }
            }
        }
    }

    /// Rows dropped so far (the queue full, or no writer).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Close the queue and wait for the writer to write what it holds. Returns the rows dropped.
    pub fn finish(&mut self) -> u64 {
        self.tx.take();
        if let Some(w) = self.writer.take() {
            let _ = w.join();
        }
        self.dropped
    }
}

impl Drop for TraceFile {
    fn drop(&mut self) {
        self.finish();
    }
}

/// The writer thread's half: the file, and the rows formatted but not yet written.
struct Writer {
    path: PathBuf,
    run: String,
    out: Option<std::fs::File>,
    /// Whole rows not yet written: written in one `write` each time, so that a kill leaves no
    /// torn row.
    pending: Vec<u8>,
    failed: bool,
    /// The columns, for a retried open.
    header: Vec<String>,
}

fn first_line(path: &Path) -> Option<String> {
    let f = std::fs::File::open(path).ok()?;
    std::io::BufReader::new(f).lines().next()?.ok()
}

impl Writer {
    fn run(&mut self, rx: &Receiver<Msg>, free: &Sender<Vec<f64>>) {
        let mut last = Instant::now();
        loop {
            match rx.recv_timeout(WRITE_EVERY) {
                Ok(Msg::Header(h)) => self.header = h,
                Ok(Msg::Row(r)) => {
                    self.append(&r);
                    let _ = free.send(r);
                }
                Err(RecvTimeoutError::Timeout) => {}
                Err(RecvTimeoutError::Disconnected) => break,
            }
            if last.elapsed() >= WRITE_EVERY && !self.pending.is_empty() {
                last = Instant::now();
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
        if self.pending.is_empty() && self.out.is_some() {
            return;
        }
        if let Err(e) = self.try_flush() {
            let lost = self.pending.iter().filter(|b| **b == b'\n').count();
            tracing::error!("{e:#}: {lost} rows of trace {} could not be written", self.path.display());
        }
    }

    fn sidecar(&self) -> PathBuf {
        let mut p = self.path.clone().into_os_string();
        p.push(".run");
        p.into()
    }

    fn open(&mut self) -> Result<()> {
        let header = self.header.join(",");
        let same_run = std::fs::read_to_string(self.sidecar()).ok().is_some_and(|r| r.trim() == self.run);
        let append = same_run && first_line(&self.path).is_some_and(|h| h == header);
        let mut out = std::fs::OpenOptions::new()
            .create(true)
            .write(true)
            .append(append)
            .truncate(!append)
            .open(&self.path)
            .with_context(|| format!("opening trace {}", self.path.display()))?;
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

    fn append(&mut self, row: &[f64]) {
        for (i, v) in row.iter().enumerate() {
            if i > 0 {
                self.pending.push(b',');
            }
            // writing to a Vec cannot fail
            let _ = write!(self.pending, "{v:.9}");
        }
        self.pending.push(b'\n');
    }

    fn try_flush(&mut self) -> Result<()> {
        if self.out.is_none() {
            if self.header.is_empty() {
                // no row was ever handed over: nothing to open
                return Ok(());
            }
            self.open()?;
        }
        if let Some(out) = self.out.as_mut() {
            out.write_all(&self.pending).with_context(|| format!("writing trace {}", self.path.display()))?;
            self.pending.clear();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh folder for one test's trace `x.csv`, and the columns `t,a`.
    fn scratch(name: &str) -> (PathBuf, PathBuf, Vec<String>) {
        let dir = std::env::temp_dir().join(format!("tracefile-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("x.csv");
        (dir, p, vec!["t".to_string(), "a".to_string()])
    }

    #[test]
    fn a_restart_into_the_same_run_appends_another_run_starts_over() {
        let (dir, p, names) = scratch("restart");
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

    #[test]
    fn a_full_queue_drops_rows_and_counts_every_one() {
        let (dir, p, names) = scratch("queue");
        // a queue of one row against a loop that pushes as fast as it can
        let mut f = TraceFile::with_queue(&p, "s", 1.0, 1);
        let n = 20_000;
        for k in 0..n {
            f.push(&names, &[k as f64, 0.5]);
        }
        let dropped = f.finish();
        let text = std::fs::read_to_string(&p).unwrap();
        let written: Vec<f64> = text.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
        // every row is either in the file, once and in order, or counted as dropped
        assert_eq!(written.len() as u64 + dropped, n as u64, "{} written, {dropped} dropped", written.len());
        assert!(written.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(text.lines().next(), Some("t,a"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
