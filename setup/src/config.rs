//! The effective configuration of a run: Table I defaults, then a TOML file (`--config`), then
//! `--set KEY=VALUE` overrides. Unknown keys are errors that name the key.

use crate::arms::{ArmSettings, OPTIONAL_KEYS};
use crate::settings::{Channels, HandSettings, ScenarioSettings};
use itasc::Invalid;
use serde::{Deserialize, Serialize};
use sim_arm::Object;
use station::config::{Loops, Solver, StationArm};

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
    pub all_threads: bool,
    pub cpus_awake: bool,
}

impl Default for RealtimeSettings {
    fn default() -> Self {
        Self { priority: 20, arm_priority: 30, all_threads: true, cpus_awake: true }
    }
}

impl RealtimeSettings {
    /// The normal scheduler, CPUs free to idle.
    pub fn off() -> Self {
        Self { priority: 0, arm_priority: 30, all_threads: false, cpus_awake: false }
    }

    /// The flags a process of a run is started with (`arm`: a `sim-arm`).
    pub fn process_args(&self, arm: bool) -> Vec<String> {
        let own = if arm && self.priority > 0 { self.arm_priority } else { self.priority };
        let mut a = vec!["--rt-priority".to_string(), own.to_string()];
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
        if self.master.side == self.slave.side {
            let side = self.master.side.name();
            return Err(Invalid::new("slave.side", format!("master and slave are both the {side} arm")).into());
        }
        self.arms()?;
        self.object.validate()?;
        self.channel.to_slave.validate().map_err(|e| e.within("channel.to_slave"))?;
        self.channel.to_master.validate().map_err(|e| e.within("channel.to_master"))?;
        self.scenario.validate()?;
        self.supervision.validate()?;
        self.teleop.validate()?;
        if self.realtime.priority > 99 {
            let p = self.realtime.priority;
            return Err(Invalid::new("realtime.priority", format!("must be 0 (off) or 1..=99, got {p}")).into());
        }
        if !(1..=99).contains(&self.realtime.arm_priority) {
            let p = self.realtime.arm_priority;
            return Err(Invalid::new("realtime.arm_priority", format!("must be 1..=99, got {p}")).into());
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
mod tests {
    use super::*;

    /// The flags each kind of process gets, and `priority = 0` turning the scheduling off.
    #[test]
    fn realtime_flags_per_process() {
        let r = RealtimeSettings::default();
        let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
        assert_eq!(
            r.process_args(false),
            s(&["--rt-priority", "20", "--rt-threads-priority", "20", "--cpu-latency-us", "0"])
        );
        assert_eq!(
            r.process_args(true),
            s(&["--rt-priority", "30", "--rt-threads-priority", "20", "--cpu-latency-us", "0"])
        );
        let off = RealtimeSettings { priority: 0, ..r };
        assert_eq!(off.process_args(true), s(&["--rt-priority", "0", "--cpu-latency-us", "0"]));
        assert_eq!(RealtimeSettings::off().process_args(true), s(&["--rt-priority", "0"]));
        let e = TeleopConfig::default().with_set("realtime.arm_priority=0").unwrap().validate().unwrap_err();
        assert!(e.to_string().contains("realtime.arm_priority"), "{e}");
    }

    #[test]
    fn defaults_are_table_one() {
        let c = TeleopConfig::default();
        let (m, s) = c.arms().unwrap();
        for a in [&m, &s] {
            assert_eq!(a.sim.kq, vec![240.0, 120.0, 100.0, 70.0, 30.0, 30.0, 30.0]);
            assert_eq!((a.sim.kd.clone(), a.sim.gravity), (vec![0.0; 7], itasc::profile::Gravity::Off));
        }
        assert_eq!((m.profile.name.as_str(), s.profile.name.as_str()), ("pr2-left", "pr2-right"));
        assert_eq!(c.loops.a.kp.axes(), [20.0; 6]);
        assert_eq!((c.loops.b.admittance_lin, c.loops.b.admittance_rot), (0.05, 0.1));
        assert_eq!(c.loops.c.kp.axes(), [1.0; 6]);
        assert_eq!((c.loops.a.weight, c.loops.b.weight, c.loops.c.weight), (1.0, 1.0, 35.0));
        assert_eq!(c.arm.interface_hz, 100.0);
        c.validate().unwrap();
    }

    #[test]
    fn set_changes_values_and_coerces() {
        let c = TeleopConfig::default().with_set("loops.a.kp=10").unwrap();
        assert_eq!(c.loops.a.kp.axes(), [10.0; 6]);
        let c = c.with_set("loops.b.weight=2").unwrap().with_set("loops.b.wrench=pose").unwrap();
        assert_eq!(c.loops.b.weight, 2.0);
        assert_eq!(c.loops.b.wrench, station::config::WrenchMode::Pose);
        let c = c.with_set("arm.kq=[200,100,100,70,30,30,30]").unwrap();
        assert_eq!(c.arms().unwrap().1.sim.kq[0], 200.0);
        let c = c.with_set("arm.gravity=compensated").unwrap();
        assert_eq!(c.arms().unwrap().0.sim.gravity, itasc::profile::Gravity::Compensated);
        let c = c.with_set("loops.c.translations=[\"z\"]").unwrap();
        assert_eq!(c.loops.c.translations, vec!["z".to_string()]);
    }

    #[test]
    fn unknown_keys_are_named() {
        let e = TeleopConfig::default().with_set("loops.a.kpp=3").unwrap_err().to_string();
        assert!(e.contains("'loops.a.kpp'") && e.contains("kp"), "{e}");
        let e = TeleopConfig::from_toml("x.toml", "[loops.b]\nadmitance_lin = 0.1\n").unwrap_err().to_string();
        assert!(e.contains("admitance_lin") && e.contains("x.toml"), "{e}");
        let e = TeleopConfig::default().with_set("rate_hz").unwrap_err().to_string();
        assert!(e.contains("KEY=VALUE"), "{e}");
        let e = TeleopConfig::default().with_set("loops.b.wrench=magic").unwrap_err().to_string();
        assert!(e.contains("magic") || e.contains("wrench"), "{e}");
        let e = TeleopConfig::default().with_set("loops.a.kp=abc").unwrap_err().to_string();
        assert!(e.contains("expected a number") && e.contains("'abc'") && !e.contains("untagged"), "{e}");
    }

    #[test]
    fn invalid_values_are_named() {
        let c = TeleopConfig::default().with_set("loops.b.admittance_lin=-1").unwrap();
        assert!(c.validate().unwrap_err().to_string().contains("loops.b.admittance_lin"));
        let c = TeleopConfig::default().with_set("channel.to_slave.loss=2").unwrap();
        assert!(c.validate().unwrap_err().to_string().contains("channel.to_slave.loss"));
        let c = TeleopConfig::default().with_set("master.registration.xyz=[0, nan, 0]").unwrap();
        assert!(c.validate().unwrap_err().to_string().contains("master.registration"));
    }

    #[test]
    fn a_robot_brings_its_rest_pose_and_its_frame() {
        let c = TeleopConfig::default().with_set("master.robot=panda").unwrap();
        let panda = itasc::profile::Profile::load("panda").unwrap();
        assert_eq!((c.master.robot.as_str(), &c.master.q0), ("panda", &panda.rest));
        assert_eq!((c.master.registration.xyz, c.master.registration.rpy), panda.teleop_frame);
        assert_eq!(c.slave, TeleopConfig::default().slave, "the slave is untouched");
        c.validate().unwrap();
        let (m, _) = c.arms().unwrap();
        assert_eq!((m.sim.kq.clone(), m.sim.kd.clone()), (panda.kq.clone(), panda.kd.clone()));
        // set after the robot, q0 stays
        let q = "master.q0=[0.1, -0.785398163, 0.0, -2.35619449, 0.0, 1.570796327, 0.785398163]";
        assert_eq!(c.with_set(q).unwrap().master.q0[0], 0.1);
        // in a file, the same
        let f = TeleopConfig::from_toml("f.toml", "[master]\nside = \"left\"\nrobot = \"panda\"\n").unwrap();
        assert_eq!(f.master, c.master);
        let back = TeleopConfig::from_toml("printed", &c.to_toml()).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn a_bad_robot_is_named() {
        let e = TeleopConfig::default().with_set("slave.robot=no-such-robot").unwrap_err().to_string();
        assert!(e.contains("slave.robot") && e.contains("no-such-robot") && e.contains("panda"), "{e}");
        let e = TeleopConfig::from_toml("f.toml", "[slave]\nside = \"right\"\nrobot = \"nope\"\n").unwrap_err();
        assert!(e.to_string().contains("f.toml") && e.to_string().contains("nope"), "{e}");
        // seven joint values for a seven-joint arm, named by the arm's key
        let c = TeleopConfig::default().with_set("master.q0=[0, 1]").unwrap();
        let e = c.validate().unwrap_err().to_string();
        assert!(e.contains("master.q0") && e.contains("pr2-left"), "{e}");
        // a joint interface faster than the arm's
        let c = TeleopConfig::default().with_set("arm.physics_hz=2000").unwrap().with_set("arm.interface_hz=2000");
        let e = c.unwrap().validate().unwrap_err().to_string();
        assert!(e.contains("arm.interface_hz") && e.contains("pr2-left") && e.contains("1000"), "{e}");
    }

    #[test]
    fn the_scale_from_the_reaches() {
        let c = TeleopConfig::default().with_set("master.robot=panda").unwrap().with_set("teleop.scale=reach").unwrap();
        let (p, r) =
            (itasc::profile::Profile::load("panda").unwrap(), itasc::profile::Profile::load("pr2-right").unwrap());
        assert_eq!(c.teleop.scale, r.reach() / p.reach());
        assert!((c.teleop.scale - 0.919).abs() < 0.01, "{}", c.teleop.scale);
        assert_eq!(TeleopConfig::default().with_set("teleop.scale=reach").unwrap().teleop.scale, 1.0);
    }

    #[test]
    fn printed_config_parses_back() {
        let c = TeleopConfig::default().with_set("loops.a.kp=7.5").unwrap();
        let back = TeleopConfig::from_toml("printed", &c.to_toml()).unwrap();
        assert_eq!(back, c);
    }

    /// Every config file the project ships parses and validates.
    #[test]
    fn shipped_configs_parse() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../deploy/configs");
        let mut n = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let p = entry.unwrap().path();
            if p.extension().is_some_and(|e| e == "toml") {
                TeleopConfig::load(Some(&p), &[]).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
                n += 1;
            }
        }
        assert!(n > 0, "no configs in {}", dir.display());
    }
}
