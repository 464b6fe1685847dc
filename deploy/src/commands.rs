//! What each `teleop` subcommand does, callable from tests: the binary parses flags into these
//! requests and calls in ([`crate`]'s `bin/teleop.rs` is dispatch only).

use anyhow::{bail, ensure, Context, Result};
use setup::{Scenario, TeleopConfig};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Print to stdout; a closed pipe (`teleop config | head`) ends the output quietly.
pub fn emit(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|_| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        r => Ok(r?),
    }
}

/// The plots a run can write, the one to open first first: the scenario's own figure, the
/// faults', then the paper's.
const PLOTS: &[&str] = &[
    "admittance.png",
    "stiffness.png",
    "force_limit.png",
    "faults.png",
    "clutch.png",
    "positions_forces.png",
    "forces_estimated.png",
];

/// What `teleop run` and `teleop compose` print at the end: the full summary.json with `json`,
/// else the short summary ([`analysis::brief`]) naming the folder and the plot to open first.
pub fn report(summary: &analysis::Summary, dir: &Path, json: bool) -> Result<()> {
    if json {
        return emit(&(serde_json::to_string_pretty(summary)? + "\n"));
    }
    let plots: Vec<&str> = PLOTS.iter().copied().filter(|p| dir.join(p).exists()).collect();
    emit(&analysis::brief::brief(summary, &dir.display().to_string(), &plots))
}

/// What `--set teleop.scale=reach` computed, to tell the user (`None` without it).
pub fn reach_note(req: &setup::RunRequest) -> Result<Option<String>> {
    if !req.sets.iter().any(|s| s.replace(' ', "") == "teleop.scale=reach") {
        return Ok(None);
    }
    Ok(Some(req.config()?.reach_note()?))
}

/// A run's folder: `out` if given, else a fresh folder under `runs/` named after `stem` (not
/// created: a sweep checks every point before it writes anything).
pub fn folder(out: Option<PathBuf>, stem: &str) -> Result<PathBuf> {
    match out {
        Some(d) => Ok(d),
        None => crate::run::fresh_dir(stem),
    }
}

/// [`folder`], created.
pub fn out_dir(out: Option<PathBuf>, stem: &str) -> Result<PathBuf> {
    let dir = folder(out, stem)?;
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    Ok(dir)
}

/// `teleop plan`: the processes' configuration files for `scenario` in `out`; returns what to
/// tell the user.
pub fn plan(
    scenario: Scenario,
    session: &str,
    duration: f64,
    epoch_unix: f64,
    cfg: TeleopConfig,
    out: &Path,
) -> Result<String> {
    protocol::keys::check_session(session).context("--session")?;
    ensure!(duration.is_finite() && duration >= 0.0, "--duration {duration}: must be >= 0");
    ensure!(
        epoch_unix.is_finite() && epoch_unix >= 0.0,
        "--epoch-unix {epoch_unix}: must be a Unix time >= 0 (0: agree)"
    );
    let mut cfg = cfg;
    scenario.adjust(&mut cfg);
    cfg.validate()?;
    let rig = setup::rig::build(scenario, &cfg)?;
    // epoch 0: the processes agree on one when they are all up
    let plan = setup::plan::plan(scenario, &cfg, &rig, session, duration, epoch_unix)?;
    plan.write(scenario, out)?;
    if epoch_unix > 0.0 {
        return Ok(format!(
            "wrote the {} plan for session '{session}' to {}: t = 0 at Unix time {epoch_unix}",
            scenario.name(),
            out.display()
        ));
    }
    Ok(format!(
        "wrote the {} plan for session '{session}' to {}: start {:?}; t = 0 comes {:.1} s after the last is up",
        scenario.name(),
        out.display(),
        setup::plan::process_names(scenario),
        teleop_zenoh::clock::MARGIN_MS as f64 / 1000.0
    ))
}

/// `teleop clutch`: one command to both stations of `session`, once a station subscribes.
pub fn clutch(pressed: bool, session: &str, timeout_s: f64, transport: &teleop_zenoh::TransportArgs) -> Result<()> {
    ensure!(timeout_s.is_finite() && timeout_s > 0.0, "--timeout {timeout_s}: must be > 0");
    let mut sender = teleop_zenoh::clutch::ClutchSender::open(transport, session)?;
    if !sender.wait_matched(Duration::from_secs_f64(timeout_s)) {
        bail!("no station of session '{session}' subscribes to its clutch within {timeout_s} s (give --connect to a station or router)");
    }
    sender.send(pressed)?;
    // the sender lingers on drop (`clutch::LINGER`) so that the reliable put leaves first
    Ok(())
}

/// `teleop model`: an arm model's tool pose and Jacobian at `q`.
#[derive(Debug, serde::Serialize)]
pub struct ModelReport {
    pub model: String,
    pub base: String,
    pub tip: String,
    pub joints: Vec<String>,
    pub q: Vec<f64>,
    /// Tool frame in the base: position (m) and rotation matrix (rows).
    pub position: [f64; 3],
    pub rotation: [[f64; 3]; 3],
    /// Geometric Jacobian, 6 x n, rows [vx vy vz wx wy wz] in the base frame.
    pub jacobian: Vec<Vec<f64>>,
}

/// Where `teleop model` takes its arm from.
pub enum ModelFrom<'a> {
    /// A URDF with its base and tip links.
    Urdf(&'a Path, &'a str, &'a str),
    /// A robot profile (a shipped name or a file): its chain with its tool frame.
    Robot(String),
    /// The shipped PR2 arm of this side.
    Pr2(itasc::pr2::Side),
}

/// The model's tool pose and Jacobian at `q`.
pub fn model(from: ModelFrom, q: Vec<f64>) -> Result<ModelReport> {
    let model = match from {
        ModelFrom::Urdf(path, base, tip) => itasc::ArmModel::from_urdf_file(path, base, tip)?,
        ModelFrom::Robot(r) => itasc::profile::Profile::load(&r).map_err(|e| anyhow::anyhow!("--robot: {e}"))?.model,
        ModelFrom::Pr2(side) => itasc::pr2::try_arm(side)?,
    };
    let q = nalgebra::DVector::from_vec(q);
    if let Err(e) = model.check_dof(&q) {
        bail!(
            "--q: {e}; give {} comma-separated joint values in rad, e.g. --q {}",
            model.dof(),
            vec!["0"; model.dof()].join(",")
        );
    }
    let (pose, jac) = model.fk_jacobian(&q);
    let r = pose.rotation_matrix();
    Ok(ModelReport {
        model: model.name.clone(),
        base: model.base.clone(),
        tip: model.tip.clone(),
        joints: model.joint_names(),
        q: q.as_slice().to_vec(),
        position: [pose.p.x, pose.p.y, pose.p.z],
        rotation: [0, 1, 2].map(|i| [0, 1, 2].map(|j| r[(i, j)])),
        jacobian: (0..6).map(|i| (0..q.len()).map(|j| jac[(i, j)]).collect()).collect(),
    })
}

/// `teleop replay`: re-plot a recording; `out` defaults to a `replay/` folder beside it.
pub fn replay(file: &Path, out: Option<PathBuf>) -> Result<PathBuf> {
    let out = out.unwrap_or_else(|| file.parent().unwrap_or(Path::new(".")).join("replay"));
    report::recording::replay(file, &out)
}

/// The machine's cores (a sweep's default jobs).
pub fn cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_model_of_a_robot_profile() {
        let p = itasc::profile::Profile::load("panda").unwrap();
        let r = model(ModelFrom::Robot("panda".into()), p.rest.clone()).unwrap();
        assert_eq!((r.base.as_str(), r.tip.as_str(), r.joints.len()), ("panda_link0", "panda_hand_tcp", 7));
        let t = p.rest_tool();
        assert_eq!(r.position, [t.p.x, t.p.y, t.p.z]);
        let e = model(ModelFrom::Robot("no-such-robot".into()), p.rest).unwrap_err().to_string();
        assert!(e.starts_with("--robot: robot profile no-such-robot: file:"), "{e}");
        let e = model(ModelFrom::Pr2(itasc::pr2::Side::Right), vec![0.0; 6]).unwrap_err().to_string();
        assert!(e.starts_with("--q:") && e.contains("7 comma-separated"), "{e}");
    }
}
