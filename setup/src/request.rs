//! What `teleop run` was asked for, and the effective configuration: file, `--set`, then the
//! dedicated flags.

use crate::config::TeleopConfig;
use crate::rig::Scenario;
use anyhow::Result;
use std::path::PathBuf;

/// Everything `teleop run` was asked for.
#[derive(Debug, Clone)]
pub struct RunRequest {
    pub scenario: Scenario,
    /// What runs it (`--in-process`, the default of `teleop run` the processes).
    pub driver: crate::Driver,
    pub duration_s: Option<f64>,
    pub rate_hz: Option<f64>,
    pub latency_ms: Option<f64>,
    pub jitter_ms: Option<f64>,
    pub loss: Option<f64>,
    pub seed: Option<u64>,
    pub config: Option<PathBuf>,
    pub sets: Vec<String>,
    pub out: Option<PathBuf>,
    pub progress: bool,
    /// As processes: also run the ROS 2 bridge (`teleop-ros2`), listening on this loopback port
    /// (0: a free one, printed).
    pub ros2_port: Option<u16>,
    /// As processes: serve the live view (Foxglove WebSocket) on this address.
    pub live: Option<String>,
    /// As processes: the bridge also connects to this endpoint (the ROS graph's router,
    /// `rmw_zenohd`), e.g. `tcp/127.0.0.1:7447`.
    pub ros2_router: Option<String>,
    /// As processes: serve the operator console (`teleop console`) on this address.
    pub console: Option<String>,
}

impl RunRequest {
    pub fn new(scenario: Scenario) -> Self {
        Self {
            scenario,
            driver: crate::Driver::InProcess,
            duration_s: None,
            rate_hz: None,
            latency_ms: None,
            jitter_ms: None,
            loss: None,
            seed: None,
            config: None,
            sets: Vec::new(),
            out: None,
            progress: false,
            ros2_port: None,
            live: None,
            ros2_router: None,
            console: None,
        }
    }

    /// The effective configuration: file, `--set`, then the dedicated flags.
    pub fn config(&self) -> Result<TeleopConfig> {
        let mut cfg = TeleopConfig::load(self.config.as_deref(), &self.sets)?;
        if let Some(r) = self.rate_hz {
            cfg.rate_hz = r;
            cfg.arm.interface_hz = r;
            if cfg.arm.physics_hz < r {
                cfg.arm.physics_hz = r;
            }
        }
        for ch in [&mut cfg.channel.to_slave, &mut cfg.channel.to_master] {
            if let Some(v) = self.latency_ms {
                ch.latency_ms = v;
            }
            if let Some(v) = self.jitter_ms {
                ch.jitter_ms = v;
            }
            if let Some(v) = self.loss {
                ch.loss = v;
            }
        }
        if let Some(s) = self.seed {
            cfg.channel.to_slave.seed = s;
            cfg.channel.to_master.seed = s.wrapping_add(1);
        }
        self.scenario.adjust(&mut cfg);
        cfg.validate()?;
        Ok(cfg)
    }
}
