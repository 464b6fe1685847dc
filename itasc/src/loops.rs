//! The constraint set as data: a station is a list of loops, each relating `o2` (this station's
//! simulated tool) to one object frame `o1i`, with a selection of outputs, a gain and a weight.
//! Adding a loop means adding an entry; the solver does not change.

use crate::pose::{Pose, Twist};
use nalgebra::{Rotation3, Vector3};

/// Output names in `chi` order: position of `o2` in `o1`, then Z-Y-X angles `(rz, ry, rx)`.
pub const AXES: [&str; 6] = ["x", "y", "z", "rz", "ry", "rx"];

/// Which rows of `chi` are constrained outputs (`C_i`, eq. 9).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Selection(pub [bool; 6]);

impl Selection {
    pub const ALL: Selection = Selection([true; 6]);

    /// Parse axis names (`x y z rz ry rx`); an unknown name is an error that names it.
    pub fn from_names<S: AsRef<str>>(names: &[S]) -> Result<Selection, crate::Invalid> {
        let mut sel = [false; 6];
        for n in names {
            let n = n.as_ref();
            let i = AXES.iter().position(|a| *a == n).ok_or_else(|| {
                crate::Invalid::new("selection", format!("unknown axis '{n}' (expected one of {AXES:?})"))
            })?;
            sel[i] = true;
        }
        Ok(Selection(sel))
    }

    pub fn count(&self) -> usize {
        self.0.iter().filter(|s| **s).count()
    }

    pub fn rows(&self) -> impl Iterator<Item = usize> + '_ {
        (0..6).filter(|i| self.0[*i])
    }
}

/// Where the loop's object frame `o1` comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum Source {
    /// Loop a: the other station's simulated tool (`o1a`), received over the network.
    Peer,
    /// Loop b: this station's real tool (`o1b`), FK of the measured joints.
    Real,
    /// Loop c: a fixed virtual fixture (`o1c`). The translational rows are expressed in the
    /// feature frame `line` (its axes say which directions are free); the rotational rows hold
    /// the orientation `hold`. Both in the arm's base frame.
    Fixture { line: Pose, hold: Rotation3<f64> },
}

/// How loop b (and loop f) estimates the wrench the joint controller balances (equations.md §4;
/// the key `loops.b.wrench`, `loops.f.wrench`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WrenchEstimate {
    /// The paper's eq. 17: `Kp,b · chi_b`, a first-order guess from the pose difference.
    Pose,
    /// Exact quasi-static wrench from the joint controller's torque: `Ko · J(qr) · (q - qr)`.
    Torque,
    /// The momentum observer's external wrench (`crate::observer`), exact in motion as at rest
    /// with a first-order lag of bandwidth `K_O`: the controller's input `tau_ext` mapped to the
    /// tool by the weighted `J⁻ᵀ` ([`crate::wrench::tool_wrench`]).
    Observer,
}

impl WrenchEstimate {
    pub fn name(self) -> &'static str {
        match self {
            WrenchEstimate::Pose => "pose",
            WrenchEstimate::Torque => "torque",
            WrenchEstimate::Observer => "observer",
        }
    }
}

/// The proportional law of a loop (eq. 10, `ydot_d = -Kp chi`).
#[derive(Debug, Clone, PartialEq)]
pub enum Gain {
    /// A fixed gain per output, 1/s.
    Fixed([f64; 6]),
    /// The on-line gain of eq. 17 that makes the simulated robot an admittance (eq. 16):
    /// `Kp,b = Jf⁻¹ 𝒦p Ko Jf`, with `𝒦p = diag(lin·I3, rot·I3)`. The eigenvalues of `Kp,b·dt`
    /// are clipped to `clip` (equations.md §4, sampling).
    Admittance { lin: f64, rot: f64, wrench: WrenchEstimate, clip: f64 },
}

/// One loop of the constraint set.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopSpec {
    pub name: String,
    pub source: Source,
    pub selection: Selection,
    pub gain: Gain,
    pub weight: f64,
    /// Share of the object frame's own motion fed forward (`u_i`, eq. 8): 1 is the printed
    /// method; less damps the relay of the two stations' motions through each other's loop a.
    pub feed_forward: f64,
}

/// Pose and twist of an object frame, as a loop sees it: the frame its translational rows use
/// and the orientation its rotational rows use (the same frame for loops a and b).
#[derive(Debug, Clone, Copy)]
pub struct ObjectFrame {
    pub p: Vector3<f64>,
    pub r_lin: Rotation3<f64>,
    pub r_rot: Rotation3<f64>,
    pub twist: Twist,
}

impl ObjectFrame {
    pub fn from_pose(pose: &Pose, twist: Twist) -> Self {
        Self { p: pose.p, r_lin: pose.r, r_rot: pose.r, twist }
    }
}
