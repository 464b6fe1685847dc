//! The arm simulator as a process: its configuration file and the real-time loop. Each
//! joint-interface period it applies the newest setpoint, runs the physics up to the wall
//! clock, and publishes the joint measurement. If its station goes silent it holds the last
//! setpoint (the joint controller keeps the arm where it was told to be).

use crate::arm::{ArmConfig, ArmSim};
use crate::world::{Hand, HandGrasp, HandMotion, Object, World};
use itasc::pr2::Side;
use nalgebra::{DVector, Vector3};
use protocol::{keys, JointMeasurement, JointSetpoint};
use serde::{Deserialize, Serialize};
use station::net::{self, NetError, Outbox};
use station::trace::Trace;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What the operator's hand does, in a file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum MotionSpec {
    Circles { radius: f64, period_s: f64, ramp_s: f64, shift: [f64; 3], shift_at_s: f64, shift_ramp_s: f64 },
    Hold { offset: [f64; 3] },
    Force { force: [f64; 3], ramp_s: f64 },
}

impl MotionSpec {
    pub fn from_motion(m: &HandMotion) -> Self {
        match m {
            HandMotion::Circles { radius, period_s, ramp_s, shift, shift_at_s, shift_ramp_s } => MotionSpec::Circles {
                radius: *radius,
                period_s: *period_s,
                ramp_s: *ramp_s,
                shift: (*shift).into(),
                shift_at_s: *shift_at_s,
                shift_ramp_s: *shift_ramp_s,
            },
            HandMotion::Hold { offset } => MotionSpec::Hold { offset: (*offset).into() },
            HandMotion::Force { force, ramp_s } => MotionSpec::Force { force: (*force).into(), ramp_s: *ramp_s },
        }
    }

    pub fn to_motion(&self) -> HandMotion {
        match self {
            MotionSpec::Circles { radius, period_s, ramp_s, shift, shift_at_s, shift_ramp_s } => HandMotion::Circles {
                radius: *radius,
                period_s: *period_s,
                ramp_s: *ramp_s,
                shift: Vector3::from(*shift),
                shift_at_s: *shift_at_s,
                shift_ramp_s: *shift_ramp_s,
            },
            MotionSpec::Hold { offset } => HandMotion::Hold { offset: Vector3::from(*offset) },
            MotionSpec::Force { force, ramp_s } => HandMotion::Force { force: Vector3::from(*force), ramp_s: *ramp_s },
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandSpec {
    pub grasp: HandGrasp,
    pub motion: MotionSpec,
}

/// Everything a `sim-arm` process needs, as one TOML file (`teleop plan` writes them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmProcessConfig {
    pub session: String,
    pub side: Side,
    pub q0: Vec<f64>,
    pub arm: ArmConfig,
    /// The operator's hand on this arm (grasping it at its start pose), if any.
    #[serde(default)]
    pub hand: Option<HandSpec>,
    /// The object this arm can touch, if any (arm base frame).
    #[serde(default)]
    pub object: Option<Object>,
    #[serde(default)]
    pub duration_s: f64,
    #[serde(default)]
    pub t0_unix: f64,
}

impl ArmProcessConfig {
    pub fn load(path: &std::path::Path) -> Result<Self, String> {
        station::process::load_toml(path, |cfg: &Self| {
            keys::check_session(&cfg.session)?;
            cfg.object.as_ref().map_or(Ok(()), |o| o.validate())
        })
    }

    /// The simulated arm at its start configuration, in its world.
    pub fn build(&self) -> Result<ArmSim, String> {
        let model = itasc::pr2::try_arm(self.side).map_err(|e| e.to_string())?;
        let q0 = DVector::from_column_slice(&self.q0);
        if q0.len() != model.dof() {
            return Err(format!("q0 has {} entries, the arm has {} joints", q0.len(), model.dof()));
        }
        let anchor = model.fk(&q0);
        let hand = self.hand.as_ref().map(|h| Hand { grasp: h.grasp, motion: h.motion.to_motion(), anchor });
        ArmSim::new(model, self.arm.clone(), q0, World { hand, object: self.object }).map_err(|e| e.to_string())
    }
}

#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct ArmReport {
    pub samples: u64,
    pub setpoints_received: u64,
    pub setpoints_rejected: u64,
    pub setpoints_refused: u64,
    pub physics_faults: u64,
}

fn side_name(s: Side) -> &'static str {
    match s {
        Side::Left => "left",
        Side::Right => "right",
    }
}

/// Sleep until period `k` starts; after an overrun, skip to the next period instead of bursting.
fn sleep_until(epoch: Instant, k: &mut u64, period: f64) {
    let next = Duration::from_secs_f64(*k as f64 * period);
    let now = epoch.elapsed();
    if next > now {
        std::thread::sleep(next - now);
    } else {
        *k = (now.as_secs_f64() / period).ceil() as u64;
    }
}

/// Run the arm until `shutdown` or its duration. Returns a trace (world forces, base frame).
pub fn run(
    cfg: &ArmProcessConfig,
    mut arm: ArmSim,
    session: &zenoh::Session,
    shutdown: Arc<AtomicBool>,
) -> Result<(Trace, ArmReport), NetError> {
    let epoch = Instant::now();
    let t0 = if cfg.t0_unix > 0.0 { cfg.t0_unix } else { station::process::unix_now() };
    let offset = station::process::unix_now() - t0;
    let name = side_name(cfg.side);
    let _token = net::alive(session, keys::alive(&cfg.session, &format!("sim-arm-{name}")))?;
    let (sp_inbox, sp_slot) = net::latest::<JointSetpoint>(session, keys::setpoint(&cfg.session, name), epoch)?;
    let mut out = Outbox::<JointMeasurement>::declare(session, keys::measurement(&cfg.session, name))?;
    let period = 1.0 / cfg.arm.interface_hz;
    let mut last_seq = None;
    let mut report = ArmReport::default();
    let mut trace = Trace::new(
        ["t", "hand_x", "hand_y", "hand_z", "contact_x", "contact_y", "contact_z"]
            .iter()
            .map(|s| s.to_string())
            .collect(),
    );
    let mut k: u64 = 0;
    tracing::info!(arm = name, session = %cfg.session, "sim-arm running");
    while !shutdown.load(Ordering::Relaxed) {
        let t = epoch.elapsed().as_secs_f64() + offset;
        if cfg.duration_s > 0.0 && t >= cfg.duration_s {
            break;
        }
        if let Some((sp, _)) = sp_slot.lock().ok().and_then(|g| g.clone()) {
            if last_seq != Some(sp.seq) {
                last_seq = Some(sp.seq);
                if !arm.set_setpoint(&DVector::from_column_slice(&sp.q)) {
                    report.setpoints_refused += 1;
                }
            }
        }
        // publish each joint-interface sample once, when the physics has reached it
        if !arm.advance_to(t.max(0.0)) && report.samples > 0 {
            k += 1;
            sleep_until(epoch, &mut k, period);
            continue;
        }
        let m = arm.measurement();
        report.samples += 1;
        let msg = JointMeasurement {
            seq: report.samples,
            t: t0 + m.t,
            qr: m.qr.as_slice().to_vec(),
            qr_dot: m.qr_dot.as_slice().to_vec(),
            tau: m.tau.as_slice().to_vec(),
        };
        if let Err(e) = out.put(&msg) {
            tracing::warn!("{e}");
        }
        let w = arm.world_wrench();
        trace.push(
            [t].into_iter().chain(w.hand.iter().take(3).copied()).chain(w.contact.iter().take(3).copied()).collect(),
        );
        k += 1;
        sleep_until(epoch, &mut k, period);
    }
    report.setpoints_received = sp_inbox.received();
    report.setpoints_rejected = sp_inbox.rejected();
    report.physics_faults = arm.faults;
    Ok((trace, report))
}
