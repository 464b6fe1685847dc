//! The faults of a compose run, each one variant with its times: what the link's schedule says
//! for it, what the launcher does and when, and where its window is measured from. Adding a
//! fault kind is a variant here, its arm in [`ComposeFault::link_schedule`] or
//! [`ComposeFault::actions`], and its arm in [`ComposeFault::measured_at_the_arm`].

use anyhow::{bail, Result};

/// A fault on the compose stack; times are run time, s.
#[derive(Debug, Clone, PartialEq)]
pub enum ComposeFault {
    /// The link cut at `at` for `len` s: a datagram that arrives or is due meanwhile is dropped,
    /// a stream's bytes wait.
    Partition { at: f64, len: f64 },
    /// The link frozen at `at` for `len` s: nothing leaves, nothing is dropped; what waited
    /// leaves at once, in order, when it thaws (a stalled path whose queue drains in a burst:
    /// the peer's poses arrive `len` s old, all together).
    Freeze { at: f64, len: f64 },
    /// A service killed (SIGKILL) at `at` and started again `down_for` s later.
    Kill { service: String, at: f64, down_for: f64 },
    /// A router restarted (killed and started at once) at `at`.
    RestartRouter { router: String, at: f64 },
}

/// What the launcher does to the stack at a time.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    Kill(String),
    Start(String),
    Restart(String),
}

impl ComposeFault {
    /// Checked against the run's services and its duration.
    pub fn check(&self, duration_s: f64) -> Result<()> {
        let within = |what: &str, at: f64| {
            if !(at.is_finite() && at > 0.0 && at < duration_s) {
                bail!("{what} at {at} s: must be inside the run (0, {duration_s}) s");
            }
            Ok(())
        };
        match self {
            ComposeFault::Partition { at, len } | ComposeFault::Freeze { at, len } => {
                let flag = if matches!(self, ComposeFault::Partition { .. }) { "partition" } else { "freeze" };
                within(&format!("--{flag}-at"), *at)?;
                if !(len.is_finite() && *len > 0.0) {
                    bail!("--{flag}-for {len}: must be > 0 s");
                }
            }
            ComposeFault::Kill { service, at, down_for } => {
                if !super::SERVICES.contains(&service.as_str()) {
                    bail!("--kill {service}: no such service (one of {})", super::SERVICES.join(", "));
                }
                within(&format!("--kill {service}"), *at)?;
                if !(down_for.is_finite() && *down_for >= 0.0) {
                    bail!("--down-for {down_for}: must be >= 0 s");
                }
            }
            ComposeFault::RestartRouter { router, at } => {
                if !(router.starts_with("router-") && super::SERVICES.contains(&router.as_str())) {
                    bail!("--router {router}: router-operator or router-remote");
                }
                within("--restart-router-at", *at)?;
            }
        }
        Ok(())
    }

    /// The link service's schedule lines for it (`SECONDS:COMMAND`).
    pub fn link_schedule(&self) -> Vec<String> {
        match self {
            ComposeFault::Partition { at, len } => vec![format!("{at}:cut"), format!("{}:heal", at + len)],
            ComposeFault::Freeze { at, len } => vec![format!("{at}:freeze"), format!("{}:thaw", at + len)],
            ComposeFault::Kill { .. } | ComposeFault::RestartRouter { .. } => Vec::new(),
        }
    }

    /// What the launcher does for it, and when.
    pub fn actions(&self) -> Vec<(f64, Action)> {
        match self {
            ComposeFault::Partition { .. } | ComposeFault::Freeze { .. } => Vec::new(),
            ComposeFault::Kill { service, at, down_for } => {
                vec![(*at, Action::Kill(service.clone())), (at + down_for, Action::Start(service.clone()))]
            }
            ComposeFault::RestartRouter { router, at } => vec![(*at, Action::Restart(router.clone()))],
        }
    }

    /// Its window as the link's schedule says, for the link's faults (the launcher's faults are
    /// windowed when their actions ran).
    pub fn scheduled_window(&self) -> Option<(f64, f64)> {
        match self {
            ComposeFault::Partition { at, len } | ComposeFault::Freeze { at, len } => Some((*at, at + len)),
            ComposeFault::Kill { .. } | ComposeFault::RestartRouter { .. } => None,
        }
    }

    /// Its label in the summary's fault figures.
    pub fn label(&self) -> String {
        match self {
            ComposeFault::Partition { .. } => "partition of the link".into(),
            ComposeFault::Freeze { .. } => "freeze of the link".into(),
            ComposeFault::Kill { service, .. } => format!("{service} killed and started again"),
            ComposeFault::RestartRouter { router, .. } => format!("{router} restarted"),
        }
    }

    /// The analysis: whether its window starts when the slave arm was last commanded (a process
    /// gone: from the arm's own record, not from when docker-compose was asked), and whether it
    /// lasts until the slave station hears its arm again (a router's restart). A link fault's
    /// window is the link's schedule.
    pub fn measured_at_the_arm(&self) -> (bool, bool) {
        match self {
            ComposeFault::Partition { .. } | ComposeFault::Freeze { .. } => (false, false),
            ComposeFault::Kill { .. } => (true, false),
            ComposeFault::RestartRouter { .. } => (true, true),
        }
    }
}

/// `SERVICE@SECONDS`.
pub fn parse_at(s: &str) -> Result<(String, f64)> {
    let (svc, at) =
        s.split_once('@').ok_or_else(|| anyhow::anyhow!("'{s}': expected SERVICE@SECONDS, e.g. slave-station@20"))?;
    if !super::SERVICES.contains(&svc) {
        bail!("'{s}': no service '{svc}' (one of {})", super::SERVICES.join(", "));
    }
    let at: f64 = at.parse().map_err(|_| anyhow::anyhow!("'{s}': '{at}' is not a number of seconds"))?;
    Ok((svc.to_string(), at))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_fault_says_its_schedule_its_actions_and_its_window() {
        let p = ComposeFault::Partition { at: 10.0, len: 2.0 };
        assert_eq!(p.link_schedule(), vec!["10:cut", "12:heal"]);
        assert!(p.actions().is_empty());
        assert_eq!(p.scheduled_window(), Some((10.0, 12.0)));
        let f = ComposeFault::Freeze { at: 10.0, len: 1.5 };
        assert_eq!(f.link_schedule(), vec!["10:freeze", "11.5:thaw"]);
        assert_eq!((f.scheduled_window(), f.measured_at_the_arm()), (Some((10.0, 11.5)), (false, false)));
        let k = ComposeFault::Kill { service: "slave-station".into(), at: 10.0, down_for: 2.0 };
        assert_eq!(
            k.actions(),
            vec![(10.0, Action::Kill("slave-station".into())), (12.0, Action::Start("slave-station".into()))]
        );
        assert_eq!((k.scheduled_window(), k.measured_at_the_arm()), (None, (true, false)));
        let r = ComposeFault::RestartRouter { router: "router-remote".into(), at: 10.0 };
        assert_eq!(r.actions(), vec![(10.0, Action::Restart("router-remote".into()))]);
        assert_eq!(r.measured_at_the_arm(), (true, true));
    }

    #[test]
    fn bad_faults_name_their_flag() {
        let err = |f: ComposeFault| f.check(30.0).unwrap_err().to_string();
        assert!(err(ComposeFault::Freeze { at: 40.0, len: 1.0 }).contains("--freeze-at at 40"));
        assert!(err(ComposeFault::Freeze { at: 10.0, len: 0.0 }).contains("--freeze-for 0"));
        assert!(err(ComposeFault::Partition { at: 10.0, len: f64::NAN }).contains("--partition-for"));
        assert!(err(ComposeFault::Kill { service: "nope".into(), at: 10.0, down_for: 2.0 }).contains("nope"));
        assert!(err(ComposeFault::RestartRouter { router: "link".into(), at: 10.0 }).contains("--router link"));
        assert!(ComposeFault::RestartRouter { router: "router-operator".into(), at: 10.0 }.check(30.0).is_ok());
        assert!(parse_at("slave-station").unwrap_err().to_string().contains("SERVICE@SECONDS"));
        assert_eq!(parse_at("link@3").unwrap(), ("link".to_string(), 3.0));
    }
}
