//! The scripted clutch (`scenario.clutch = [[t_on, t_off], ...]`): the commands a scenario sends
//! on the clutch key, at the run's times. In virtual time the harness hands them to both station
//! nodes; as processes the launcher publishes them over Zenoh, as `teleop clutch` does.

use itasc::Invalid;
use protocol::ClutchCmd;

/// Check a clutch script: each window `[t_on, t_off]` finite, `0 <= t_on < t_off`, in order and
/// not overlapping.
pub fn validate(windows: &[[f64; 2]]) -> Result<(), Invalid> {
    windows_under("scenario.clutch", windows)
}

/// Check time windows `[from, to]` set at `key`: each finite, `0 <= from < to`, in order and not
/// overlapping.
pub fn windows_under(key: &str, windows: &[[f64; 2]]) -> Result<(), Invalid> {
    let mut last = f64::NEG_INFINITY;
    for (i, [on, off]) in windows.iter().enumerate() {
        if !(on.is_finite() && off.is_finite() && *on >= 0.0 && on < off) {
            return Err(Invalid::new(key, format!("window {i} is [{on}, {off}]: need 0 <= start < end")));
        }
        if *on <= last {
            return Err(Invalid::new(key, format!("window {i} starts at {on} s, before the previous one ended")));
        }
        last = *off;
    }
    Ok(())
}

/// The script's commands in time order.
#[derive(Debug, Clone)]
pub struct ClutchScript {
    events: Vec<(f64, bool)>,
    next: usize,
}

impl ClutchScript {
    pub fn new(windows: &[[f64; 2]]) -> Self {
        Self { events: windows.iter().flat_map(|[on, off]| [(*on, true), (*off, false)]).collect(), next: 0 }
    }

    pub fn is_empty(&self) -> bool {
        self.events.is_empty()
    }

    /// The command due at `t` (the newest one, if several came due since the last call).
    pub fn due(&mut self, t: f64) -> Option<ClutchCmd> {
        let mut cmd = None;
        while let Some((_, clutched)) = self.events.get(self.next).copied().filter(|(at, _)| *at <= t) {
            self.next += 1;
            cmd = Some(ClutchCmd { seq: self.next as u64, clutched });
        }
        cmd
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn script_in_order() {
        let mut s = ClutchScript::new(&[[1.0, 2.0], [3.0, 3.5]]);
        assert_eq!(s.due(0.5), None);
        assert_eq!(s.due(1.0), Some(ClutchCmd { seq: 1, clutched: true }));
        assert_eq!(s.due(1.5), None);
        assert_eq!(s.due(3.6), Some(ClutchCmd { seq: 4, clutched: false }), "the newest of those due");
        assert!(validate(&[[1.0, 2.0], [3.0, 3.5]]).is_ok());
        assert!(validate(&[[2.0, 1.0]]).unwrap_err().to_string().contains("scenario.clutch"));
        assert!(validate(&[[1.0, 3.0], [2.0, 4.0]]).is_err(), "overlap");
        assert!(validate(&[[f64::NAN, 3.0]]).is_err());
    }
}
