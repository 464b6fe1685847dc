//! The effective configuration of a run: Table I defaults, then a TOML file (`--config`), then
//! `--set KEY=VALUE` overrides. Unknown keys are errors that name the key.

use crate::settings::{Channels, HandSettings, ScenarioSettings};
use itasc::Invalid;
use serde::{Deserialize, Serialize};
use sim_arm::Object;
use station::config::{Loops, Solver, StationArm};

mod arm;
mod hardware;
pub use arm::{ArmSettings, OPTIONAL_KEYS};
pub use hardware::{ArmHardware, Hardware};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TeleopConfig {
    /// Controller rate of both stations, Hz (default: the arms' interface rate, 100 Hz).
    pub rate_hz: f64,
    /// The master arm (left) and slave arm (right): side, robot profile, start joints,
    /// registration.
    pub master: StationArm,
    pub slave: StationArm,
    /// Both arms' simulation; their joint controllers are their profiles' (Table I `Kq` for the
    /// PR2) unless `arm.kq` / `arm.kd` / `arm.gravity` are set.
    pub arm: ArmSettings,
    pub loops: Loops,
    pub solver: Solver,
    /// The operator's hand on the master arm.
    pub hand: HandSettings,
    /// The object the slave touches in the `teleop` and `fixture` scenarios, in the slave's
    /// teleoperation frame (`slave.registration`), so that it sits where it does for any arm.
    pub object: Object,
    pub scenario: ScenarioSettings,
    /// The pose channel into each station.
    pub channel: Channels,
    /// Peer and arm timeouts, extrapolation, re-engagement ramp.
    pub supervision: station::Supervision,
    /// The pair's own settings: the passivity layer (`teleop.passivity`) and motion scaling
    /// (`teleop.scale`).
    pub teleop: station::config::TeleopSettings,
    /// How the processes schedule their loops (`realtime.priority`).
    pub realtime: RealtimeSettings,
    /// What stands in for each arm's hardware as processes (`sim-arm`, `mujoco`, `robot`).
    pub hardware: Hardware,
}

/// How the processes schedule themselves. `priority` > 0 runs each process's loop thread under
/// `SCHED_FIFO` at that priority (1..=99; Linux, needs root or `CAP_SYS_NICE`, else the process
/// warns and runs normally); 0 leaves it to the normal scheduler. `all_threads` puts every thread
/// of the process there (`--rt-threads-priority`: zenoh's receive and transmit threads too, which
/// the loop waits on). An arm's loop thread runs at `arm_priority` (`--rt-priority`), above every
/// other thread: its deadlines are the rig's clock, as the PR2's own real-time loop is. `cpus_awake` holds the CPUs' idle-exit latency at 0 µs while each process runs
/// (`--cpu-latency-us 0`, [`realtime::idle::CpuLatency`]): no CPU halts, so no wake-up waits for a
/// halted (virtual) CPU; it burns the machine's idle time meanwhile.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RealtimeSettings {
    pub priority: u8,
    pub arm_priority: u8,
    /// A zenoh router's (every thread): between the stations' and the arms', so that the
    /// stations' loops cannot starve the poses' path.
    pub router_priority: u8,
    pub all_threads: bool,
    pub cpus_awake: bool,
}

impl Default for RealtimeSettings {
    fn default() -> Self {
        Self { priority: 20, arm_priority: 30, router_priority: 25, all_threads: true, cpus_awake: true }
    }
}

impl RealtimeSettings {
    /// The normal scheduler, CPUs free to idle.
    pub fn off() -> Self {
        Self { priority: 0, arm_priority: 30, router_priority: 25, all_threads: false, cpus_awake: false }
    }

    /// A process's loop-thread priority (`arm`: a `sim-arm`, above the stations; 0 for all when
    /// the stations run under the normal scheduler).
    pub fn loop_priority(&self, arm: bool) -> u8 {
        if arm && self.priority > 0 {
            self.arm_priority
        } else {
            self.priority
        }
    }

    /// A router's priority (0 when the stations run under the normal scheduler).
    pub fn router(&self) -> u8 {
        if self.priority > 0 {
            self.router_priority
        } else {
            0
        }
    }

    /// The flags a process of a run is started with (`arm`: a `sim-arm`).
    pub fn process_args(&self, arm: bool) -> Vec<String> {
        let mut a = vec!["--rt-priority".to_string(), self.loop_priority(arm).to_string()];
        if self.all_threads && self.priority > 0 {
            a.extend(["--rt-threads-priority".to_string(), self.priority.to_string()]);
        }
        if self.cpus_awake {
            a.extend(["--cpu-latency-us".to_string(), "0".to_string()]);
        }
        a
    }
}

impl Default for TeleopConfig {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            master: StationArm::paper(itasc::pr2::Side::Left),
            slave: StationArm::paper(itasc::pr2::Side::Right),
            arm: ArmSettings::default(),
            loops: Loops::default(),
            solver: Solver::default(),
            hand: HandSettings::default(),
            // 8 cm ahead of the slave's tool at rest, facing it (the PR2's: x = 0.70 m in its base)
            object: Object { point: [0.08, 0.0, 0.0], ..Object::default() },
            scenario: ScenarioSettings::default(),
            channel: Channels::default(),
            supervision: station::Supervision::default(),
            teleop: Default::default(),
            realtime: RealtimeSettings::default(),
            hardware: Hardware::default(),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("config file {path}: {message}")]
    File { path: String, message: String },
    #[error("--set {arg}: expected KEY=VALUE")]
    SetSyntax { arg: String },
    #[error("--set {arg}: unknown key '{key}'{hint}")]
    UnknownKey { arg: String, key: String, hint: String },
    #[error("--set {arg}: {message}")]
    SetValue { arg: String, message: String },
    #[error("config: {0}")]
    Invalid(#[from] Invalid),
}

impl TeleopConfig {
    pub fn from_toml(path: &str, text: &str) -> Result<Self, ConfigError> {
        toml::from_str(text).map_err(|e| ConfigError::File { path: path.into(), message: e.to_string() })
    }

    pub fn load(path: Option<&std::path::Path>, sets: &[String]) -> Result<Self, ConfigError> {
        let mut cfg = match path {
            None => TeleopConfig::default(),
            Some(p) => {
                let name = p.display().to_string();
                let text = std::fs::read_to_string(p)
                    .map_err(|e| ConfigError::File { path: name.clone(), message: e.to_string() })?;
                Self::from_toml(&name, &text)?
            }
        };
        for s in sets {
            cfg = cfg.with_set(s)?;
        }
        let hw = cfg.hardware;
        hw.apply(&mut cfg.master, &mut cfg.slave);
        cfg.validate()?;
        Ok(cfg)
    }

    /// Apply one `KEY=VALUE` (dotted key, TOML value; bare words are strings).
    pub fn with_set(&self, arg: &str) -> Result<Self, ConfigError> {
        let (key, raw) = arg.split_once('=').ok_or_else(|| ConfigError::SetSyntax { arg: arg.into() })?;
        let key = key.trim();
        if key == "teleop.scale" && raw.trim() == "reach" {
            let scale = self.reach_scale()?;
            return self.with_set(&format!("teleop.scale={scale:?}"));
        }
        let mut root = toml::Value::try_from(self)
            .map_err(|e| ConfigError::SetValue { arg: arg.into(), message: e.to_string() })?;
        let mut node = &mut root;
        let parts: Vec<&str> = key.split('.').collect();
        for (i, part) in parts.iter().enumerate() {
            let table = node.as_table_mut().ok_or_else(|| ConfigError::UnknownKey {
                arg: arg.into(),
                key: key.into(),
                hint: format!(" ('{}' is not a table)", parts[..i].join(".")),
            })?;
            if i + 1 == parts.len() && OPTIONAL_KEYS.contains(&key) && !table.contains_key(*part) {
                table.insert(part.to_string(), toml::Value::Array(Vec::new()));
            }
            // a new robot brings its own rest pose and teleoperation frame
            if parts.len() == 2 && i == 1 && *part == "robot" && ["master", "slave"].contains(&parts[0]) {
                table.remove("q0");
                table.remove("registration");
            }
            if !table.contains_key(*part) {
                let known: Vec<&String> = table.keys().collect();
                return Err(ConfigError::UnknownKey {
                    arg: arg.into(),
                    key: key.into(),
                    hint: format!(
                        " (known keys here: {})",
                        known.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                    ),
                });
            }
            node = table.get_mut(*part).expect("checked");
        }
        let expected = describe(node);
        let parsed = parse_value(raw.trim());
        *node = coerce_like(node, parsed);
        root.try_into().map_err(|e: toml::de::Error| {
            let why = e.message();
            // serde's words for an untagged enum say nothing a user can act on
            let why = if why.contains("untagged") { String::new() } else { format!(": {why}") };
            ConfigError::SetValue {
                arg: arg.into(),
                message: format!("expected {expected}, got '{}'{why}", raw.trim()),
            }
        })
    }

    /// Every error names the key, e.g. `config: loops.a.kp: must be finite and >= 0, got [...]`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        itasc::invalid::positive("rate_hz", self.rate_hz)?;
        self.loops.validate()?;
        self.loops.observer.validate(self.rate_hz)?;
        self.master.validate().map_err(|e| e.within("master"))?;
        self.slave.validate().map_err(|e| e.within("slave"))?;
        self.hardware.validate(&self.master, &self.slave)?;
        if self.master.side == self.slave.side {
            let side = self.master.side.name();
            return Err(Invalid::new("slave.side", format!("master and slave are both the {side} arm")).into());
        }
        self.arms()?;
        self.object.validate()?;
        self.channel.to_slave.validate().map_err(|e| e.within("channel.to_slave"))?;
        self.channel.to_master.validate().map_err(|e| e.within("channel.to_master"))?;
        if !self.channel.slave_clock_ms.is_finite() {
            return Err(Invalid::new(
                "channel.slave_clock_ms",
                format!("must be a finite number of ms, got {}", self.channel.slave_clock_ms),
            )
            .into());
        }
        self.scenario.validate()?;
        self.supervision.validate()?;
        self.teleop.validate()?;
        self.check_scale()?;
        if self.realtime.priority > 99 {
            let p = self.realtime.priority;
            return Err(Invalid::new("realtime.priority", format!("must be 0 (off) or 1..=99, got {p}")).into());
        }
        if !(1..=99).contains(&self.realtime.arm_priority) {
            let p = self.realtime.arm_priority;
            return Err(Invalid::new("realtime.arm_priority", format!("must be 1..=99, got {p}")).into());
        }
        if !(1..=99).contains(&self.realtime.router_priority) {
            let p = self.realtime.router_priority;
            return Err(Invalid::new("realtime.router_priority", format!("must be 1..=99, got {p}")).into());
        }
        let h = &self.hand;
        itasc::invalid::positive("hand.period_s", h.period_s)?;
        itasc::invalid::non_negative("hand.radius_m", h.radius_m)?;
        itasc::invalid::non_negative("hand.ramp_s", h.ramp_s)?;
        Ok(())
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot print config: {e}"))
    }
}

/// What kind of value a key holds, with its current value, for an error message.
fn describe(v: &toml::Value) -> String {
    use toml::Value as V;
    let kind = match v {
        V::Float(_) | V::Integer(_) => "a number",
        V::Boolean(_) => "true or false",
        V::String(_) => "a word",
        V::Array(a) if a.len() == 6 && a.iter().all(|x| x.is_float()) => "a number, or a list of six (x y z rz ry rx)",
        V::Array(_) => "a list",
        _ => "a table",
    };
    format!("{kind} (now {v})")
}

fn parse_value(raw: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").unwrap_or(toml::Value::String(raw.into())),
        Err(_) => toml::Value::String(raw.into()),
    }
}

/// Integers where the default is a float (and arrays of them) become floats.
fn coerce_like(old: &toml::Value, new: toml::Value) -> toml::Value {
    use toml::Value as V;
    match (old, new) {
        (V::Float(_), V::Integer(i)) => V::Float(i as f64),
        (V::Array(o), V::Array(n)) => {
            let proto = o.first().cloned();
            V::Array(
                n.into_iter()
                    .map(|v| match &proto {
                        Some(p) => coerce_like(p, v),
                        None => v,
                    })
                    .collect(),
            )
        }
        // a gain given for all axes where the default lists six, or the reverse
        (V::Array(o), V::Integer(i)) if o.first().is_some_and(|p| p.is_float()) => V::Float(i as f64),
        (_, n) => n,
    }
}

#[cfg(test)]
mod tests;
