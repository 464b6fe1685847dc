//! Station configuration: the loops (Table I defaults), the solver, the arm a station drives and
//! where its teleoperation frame sits. Every struct rejects unknown keys.

use itasc::loops::{Gain, LoopSpec, Selection, Source};
use itasc::pose::Pose;
use itasc::solver::SolverConfig;
use itasc::Invalid;
use serde::{Deserialize, Serialize};

mod arm;
mod driver;
mod observer;
mod teleop;
pub use arm::{pose_from, Frame, StationArm, RIGHT_Q0};
pub use driver::{ArmDriver, DriverReport, Effort};
pub use observer::ObserverSettings;
pub use teleop::{Registration, TeleopSettings};

/// A gain given for all six outputs at once, or per output (`x y z rz ry rx`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum PerAxis {
    All(f64),
    Axes([f64; 6]),
}

impl PerAxis {
    pub fn axes(&self) -> [f64; 6] {
        match self {
            PerAxis::All(v) => [*v; 6],
            PerAxis::Axes(a) => *a,
        }
    }
}

/// Loop a, teleoperation: `o2` ↔ the other station's simulated tool.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopA {
    /// `Kp,a`, 1/s (Table I: 20).
    pub kp: PerAxis,
    /// `w_a` (Table I: 1).
    pub weight: f64,
    /// Share of the other simulated robot's twist fed forward. The printed method uses all of
    /// it (1.0); with stations that step unsynchronised (as real processes do) that is
    /// marginally stable and grows into a 1.5 Hz oscillation, so the default keeps 90 %.
    pub feed_forward: f64,
}

impl Default for LoopA {
    fn default() -> Self {
        Self { kp: PerAxis::All(20.0), weight: 1.0, feed_forward: 0.9 }
    }
}

/// `loops.b.wrench`, `loops.f.wrench`: the wrench estimate, as the controller takes it.
pub use itasc::WrenchEstimate;

/// Loop b, backdrivability: `o2` ↔ the real tool, with the on-line gain of eq. 17.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopB {
    /// Admittance `𝒦p`: translation m/(s·N) and rotation rad/(s·N·m) (Table I: 0.05, 0.1).
    pub admittance_lin: f64,
    pub admittance_rot: f64,
    /// `w_b` (Table I: 1).
    pub weight: f64,
    pub wrench: WrenchEstimate,
    /// With `wrench = observer`: loop b reads the quasi-static estimate plus the observer's
    /// correction for the arm's own dynamics, low-passed at this bandwidth (1/s), so that it is
    /// exact below it and keeps the quasi-static, lag-free stiffness above it; 0 reads the
    /// observer alone. On the observer loop b is an admittance against the world
    /// (`feed_forward` is not applied: the exact force with the real tool's twist fed forward
    /// would integrate the force into the gap).
    pub correction_bandwidth: f64,
    /// With `wrench = observer`: the share of the model's joint damping the correction takes
    /// off, in [0, 1] (the operator feels the rest of the arm's damping). All of it makes the
    /// arm lightest, but a model whose damping is higher than the arm's then feeds the arm's
    /// velocity back positively (the `stiffness` scenario oscillated with the model's damping
    /// 30 % high); 0.7 stays below the arm's own damping for a model up to 1/0.7 = 43 % high.
    pub damping_compensation: f64,
    /// The share of the arm's joint controller D term cancelled through the setpoint, in [0, 1]:
    /// the setpoint leads the simulated robot by `share · Kq⁻¹ Kd q̇r`, the arm's measured joint
    /// velocity ([`crate::Station::setpoint_lead`]), so that the operator's hand drags only
    /// `1 − share` of the D term. No effect on an arm without a D term (the PR2).
    pub d_compensation: f64,
    /// Upper bound on each eigenvalue of `Kp,b · dt`.
    pub clip: f64,
    /// Share of the real tool's twist fed forward (`t_u` of eq. 16; the printed method: 1.0).
    /// Below 1 the station is closer to a pure admittance, which is passive at its coupling
    /// port (see the README's delay findings).
    pub feed_forward: f64,
}

impl Default for LoopB {
    fn default() -> Self {
        Self {
            admittance_lin: 0.05,
            admittance_rot: 0.1,
            weight: 1.0,
            wrench: WrenchEstimate::Torque,
            correction_bandwidth: 5.0,
            damping_compensation: 0.7,
            d_compensation: 0.9,
            clip: 1.0,
            feed_forward: 1.0,
        }
    }
}

/// Loop c, the virtual fixture (slave only, fixture scenario). Frames are given in the
/// teleoperation frame: `line_*` places the feature frame of the translational rows (its axes
/// name the free and constrained directions), `hold_rpy` the orientation the rotational rows hold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopC {
    /// `Kp,c`, 1/s (Table I: 1).
    pub kp: PerAxis,
    /// `w_c` (Table I: 35).
    pub weight: f64,
    /// Constrained translations of the feature frame `line_*`: the paper's fixture is a line
    /// along x (`["y", "z"]`); a plane constrains one (e.g. `["z"]`).
    pub translations: Vec<String>,
    /// Also hold the orientation `hold_rpy` (the paper: yes, all but x constrained).
    pub hold_rotation: bool,
    pub line_xyz: [f64; 3],
    pub line_rpy: [f64; 3],
    pub hold_rpy: [f64; 3],
}

impl Default for LoopC {
    fn default() -> Self {
        Self {
            kp: PerAxis::All(1.0),
            weight: 35.0,
            translations: vec!["y".into(), "z".into()],
            hold_rotation: true,
            line_xyz: [0.0; 3],
            line_rpy: [0.0; 3],
            hold_rpy: [0.0; 3],
        }
    }
}

/// Loop f, the force limit (slave only; `itasc::force_limit`): off while `threshold_n` is 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LoopF {
    /// `F_max`, N: the contact force the slave may exert (0: no limit).
    pub threshold_n: f64,
    /// `𝒦f`, m/(s·N) (the same order as loop b's 𝒦p).
    pub admittance: f64,
    /// `w_f` (as loop c's fixture weight: it must outweigh loop a).
    pub weight: f64,
    /// The row fades in over `[(1 - band) F_max, F_max]`.
    pub band: f64,
    /// The force it reads: `torque` (quasi-static) or `observer`.
    pub wrench: WrenchEstimate,
}

impl Default for LoopF {
    fn default() -> Self {
        Self { threshold_n: 0.0, admittance: 0.05, weight: 35.0, band: 0.2, wrench: WrenchEstimate::Torque }
    }
}

impl LoopF {
    pub fn to_core(&self) -> Option<itasc::force_limit::ForceLimit> {
        (self.threshold_n > 0.0).then_some(itasc::force_limit::ForceLimit {
            threshold: self.threshold_n,
            admittance: self.admittance,
            weight: self.weight,
            band: self.band,
            estimate: self.wrench,
        })
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Loops {
    pub a: LoopA,
    pub b: LoopB,
    pub c: LoopC,
    pub f: LoopF,
    pub observer: ObserverSettings,
}

impl Loops {
    /// The spring loop a makes between the two simulated tools, per translational axis (eq. 20:
    /// `Ke = Kp,a w_a² / (𝒦p w_b²)`, N/m).
    pub fn coupling_stiffness(&self) -> nalgebra::Vector3<f64> {
        let k = self.a.kp.axes();
        let s = self.a.weight.powi(2) / (self.b.admittance_lin * self.b.weight.powi(2));
        nalgebra::Vector3::new(k[0], k[1], k[2]) * s
    }

    /// Loop a's feed-forward share over its gain per translational axis, s.
    pub fn coupling_lead(&self) -> nalgebra::Vector3<f64> {
        let k = self.a.kp.axes();
        let ff = self.a.feed_forward;
        nalgebra::Vector3::new(k[0], k[1], k[2]).map(|k| if k > 0.0 { ff / k } else { 0.0 })
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Solver {
    pub sigma_threshold: f64,
    pub max_damping: f64,
}

impl Default for Solver {
    fn default() -> Self {
        let d = SolverConfig::default();
        Self { sigma_threshold: d.sigma_threshold, max_damping: d.max_damping }
    }
}

impl Solver {
    pub fn to_core(&self) -> SolverConfig {
        SolverConfig { sigma_threshold: self.sigma_threshold, max_damping: self.max_damping }
    }
}

fn validate_gain(name: &str, v: &[f64]) -> Result<(), Invalid> {
    if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
        return Err(Invalid::new(name, format!("must be finite and >= 0, got {v:?}")));
    }
    Ok(())
}

impl Loops {
    /// Every key is named as `loops.<loop>.<key>`.
    pub fn validate(&self) -> Result<(), Invalid> {
        validate_gain("loops.a.kp", &self.a.kp.axes())?;
        validate_gain("loops.c.kp", &self.c.kp.axes())?;
        for (n, w) in
            [("loops.a.weight", self.a.weight), ("loops.b.weight", self.b.weight), ("loops.c.weight", self.c.weight)]
        {
            itasc::invalid::positive(n, w)?;
        }
        for (n, ff) in [("loops.a.feed_forward", self.a.feed_forward), ("loops.b.feed_forward", self.b.feed_forward)] {
            if !(0.0..=1.0).contains(&ff) {
                return Err(Invalid::new(n, format!("must be in [0, 1], got {ff}")));
            }
        }
        let b = &self.b;
        for (n, v) in [
            ("loops.b.admittance_lin", b.admittance_lin),
            ("loops.b.admittance_rot", b.admittance_rot),
            ("loops.b.clip", b.clip),
        ] {
            itasc::invalid::positive(n, v)?;
        }
        if let Some(bad) = self.c.translations.iter().find(|t| !["x", "y", "z"].contains(&t.as_str())) {
            return Err(Invalid::new("loops.c.translations", format!("'{bad}' is not a translation axis (x, y or z)")));
        }
        itasc::invalid::non_negative("loops.b.correction_bandwidth", b.correction_bandwidth)?;
        if !(0.0..=1.0).contains(&b.damping_compensation) {
            return Err(Invalid::new(
                "loops.b.damping_compensation",
                format!("must be in [0, 1], got {}", b.damping_compensation),
            ));
        }
        if !(0.0..=1.0).contains(&b.d_compensation) {
            return Err(Invalid::new("loops.b.d_compensation", format!("must be in [0, 1], got {}", b.d_compensation)));
        }
        itasc::invalid::non_negative("loops.f.threshold_n", self.f.threshold_n)?;
        itasc::invalid::positive("loops.f.admittance", self.f.admittance)?;
        itasc::invalid::positive("loops.f.weight", self.f.weight)?;
        if self.f.wrench == WrenchEstimate::Pose {
            return Err(Invalid::new(
                "loops.f.wrench",
                "must be torque or observer (the pose estimate has no force limit)",
            ));
        }
        if !(0.0..1.0).contains(&self.f.band) {
            return Err(Invalid::new("loops.f.band", format!("must be in [0, 1), got {}", self.f.band)));
        }
        if self.c.translations.is_empty() && !self.c.hold_rotation {
            return Err(Invalid::new("loops.c", "constrains nothing: give translations or hold_rotation = true"));
        }
        Ok(())
    }

    pub fn loop_a(&self) -> LoopSpec {
        LoopSpec {
            name: "a".into(),
            source: Source::Peer,
            selection: Selection::ALL,
            gain: Gain::Fixed(self.a.kp.axes()),
            weight: self.a.weight,
            feed_forward: self.a.feed_forward,
        }
    }

    pub fn loop_b(&self) -> LoopSpec {
        let b = &self.b;
        LoopSpec {
            name: "b".into(),
            source: Source::Real,
            selection: Selection::ALL,
            gain: Gain::Admittance { lin: b.admittance_lin, rot: b.admittance_rot, wrench: b.wrench, clip: b.clip },
            weight: b.weight,
            feed_forward: b.feed_forward,
        }
    }

    /// The outputs loop c constrains.
    pub fn fixture_selection(&self) -> Selection {
        let mut names: Vec<&str> = self.c.translations.iter().map(|s| s.as_str()).collect();
        if self.c.hold_rotation {
            names.extend(["rz", "ry", "rx"]);
        }
        Selection::from_names(&names).expect("validated")
    }

    /// Loop c with its frames mapped from the teleoperation frame to the arm base.
    pub fn loop_c(&self, registration: &Pose) -> LoopSpec {
        let c = &self.c;
        let line = registration.compose(&pose_from(&c.line_xyz, &c.line_rpy));
        let hold = registration.r * pose_from(&[0.0; 3], &c.hold_rpy).r;
        LoopSpec {
            name: "c".into(),
            source: Source::Fixture { line, hold },
            selection: self.fixture_selection(),
            gain: Gain::Fixed(c.kp.axes()),
            weight: c.weight,
            feed_forward: 1.0,
        }
    }
}
