//! A progress line for long runs: rewritten in place on a terminal, a line per step otherwise.

use std::io::IsTerminal;

pub struct Progress {
    label: String,
    total: f64,
    unit: &'static str,
    show: bool,
    tty: bool,
    /// Non-terminal output prints when the value crosses a multiple of this.
    every: f64,
    last: f64,
}

impl Progress {
    pub fn new(label: &str, total: f64, unit: &'static str, show: bool) -> Self {
        let tty = std::io::stderr().is_terminal();
        Self { label: label.into(), total, unit, show, tty, every: (total / 10.0).max(1e-9), last: f64::NEG_INFINITY }
    }

    pub fn update(&mut self, value: f64) {
        if !self.show {
            return;
        }
        if self.tty {
            eprint!("\r[teleop] {} {value:6.1}/{:.1} s {}", self.label, self.total, self.unit);
        } else if (value / self.every).floor() > (self.last / self.every).floor() {
            eprintln!("[teleop] {} {value:6.1}/{:.1} s {}", self.label, self.total, self.unit);
        }
        self.last = value;
    }

    pub fn finish(&mut self) {
        if self.show && self.tty {
            eprintln!();
        }
    }
}
