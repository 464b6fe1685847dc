//! What runs an experiment's pair: its driver, one word for it from the flag (`--driver`) to the
//! summary's `driver` field. The launcher's one `match` on it is `deploy::run::run`.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Driver {
    /// Both stations and arms in this process, in virtual time (much faster than real time).
    #[default]
    InProcess,
    /// In this process, paced by the wall clock (the console's `--in-process`).
    RealTime,
    /// The four processes over Zenoh on loopback (peer mode, no router).
    Processes,
    /// The two docker-compose sites: their routers, the link service between them.
    Compose,
}

impl Driver {
    pub const ALL: [Driver; 4] = [Driver::InProcess, Driver::RealTime, Driver::Processes, Driver::Compose];

    pub fn name(self) -> &'static str {
        match self {
            Driver::InProcess => "in-process",
            Driver::RealTime => "real-time",
            Driver::Processes => "processes",
            Driver::Compose => "compose",
        }
    }

    /// Whether the stations and arms are processes of their own (else in this process).
    pub fn processes(self) -> bool {
        matches!(self, Driver::Processes | Driver::Compose)
    }
}

impl std::fmt::Display for Driver {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Driver {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Driver::ALL.into_iter().find(|d| d.name() == s).ok_or_else(|| {
            let names: Vec<&str> = Driver::ALL.iter().map(|d| d.name()).collect();
            format!("driver '{s}': one of {}", names.join(", "))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_name_from_the_flag_to_the_summary() {
        for d in Driver::ALL {
            assert_eq!(d.name().parse::<Driver>(), Ok(d));
            assert_eq!(serde_json::to_value(d).unwrap(), serde_json::Value::String(d.name().into()));
        }
        let e = "docker".parse::<Driver>().unwrap_err();
        assert!(e.contains("'docker'") && e.contains("in-process, real-time, processes, compose"), "{e}");
        assert!(Driver::Compose.processes() && !Driver::RealTime.processes() && !Driver::InProcess.processes());
    }
}
