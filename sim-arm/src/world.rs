//! The world one arm touches, as wrenches at its tool frame (base coordinates):
//! an operator's hand (a spring-damper pulling the tool toward a scripted hand pose, or a constant
//! force) and a rigid object (a unilateral stiff contact with a half-space).

use itasc::pose::{rotation_vector, Pose, Twist};
use nalgebra::{Vector3, Vector6};
use serde::{Deserialize, Serialize};

/// Spring-damper of the operator's grasp.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandGrasp {
    /// N/m and N·s/m at the tool point.
    pub k_lin: f64,
    pub d_lin: f64,
    /// N·m/rad and N·m·s/rad about the tool frame.
    pub k_rot: f64,
    pub d_rot: f64,
}

impl Default for HandGrasp {
    fn default() -> Self {
        Self { k_lin: 600.0, d_lin: 20.0, k_rot: 3.0, d_rot: 0.2 }
    }
}

/// What the hand does, relative to the tool pose where it grasped the arm (`anchor`).
#[derive(Debug, Clone, PartialEq)]
pub enum HandMotion {
    /// Circles in the base x-y plane around `anchor + shift(t)`. The radius grows from zero over
    /// `ramp_s`; `shift(t)` moves the centre by `shift` starting at `shift_at_s`, over `shift_ramp_s`.
    Circles { radius: f64, period_s: f64, ramp_s: f64, shift: Vector3<f64>, shift_at_s: f64, shift_ramp_s: f64 },
    /// Hold the tool at `anchor + offset`, with the anchor's orientation.
    Hold { offset: Vector3<f64> },
    /// A constant force (no spring), ramped in over `ramp_s`.
    Force { force: Vector3<f64>, ramp_s: f64 },
    /// A person's hand: the tool pulled toward `anchor + offset`, the offset set as the run goes
    /// ([`Hand::set_live`], from an operator console), within [`LIVE_REACH_M`] per axis.
    Live { offset: Vector3<f64> },
}

/// How far a live hand's target may go from where it grasped the arm, per axis, m: a target
/// beyond is clamped (and the clamp reported to the console).
pub const LIVE_REACH_M: f64 = 0.25;

#[derive(Debug, Clone, PartialEq)]
pub struct Hand {
    pub grasp: HandGrasp,
    pub motion: HandMotion,
    pub anchor: Pose,
    /// Windows `[t_off, t_on]` (s) in which the operator lets go of the arm: no force at all.
    /// At `t_on` the hand takes the arm again where it is, and its target returns from there to
    /// the script over [`REGRASP_S`] (a person grasps the arm where it came to rest).
    pub releases: Vec<[f64; 2]>,
    /// Where the tool was when the hand took it again, per release window (state of the run).
    pub regrasped: std::cell::RefCell<Vec<Option<Vector3<f64>>>>,
}

/// How long the hand's target takes to return to its script after it took the arm again, s.
pub const REGRASP_S: f64 = 4.0;

impl Hand {
    pub fn new(grasp: HandGrasp, motion: HandMotion, anchor: Pose, releases: Vec<[f64; 2]>) -> Self {
        let regrasped = std::cell::RefCell::new(vec![None; releases.len()]);
        Self { grasp, motion, anchor, releases, regrasped }
    }
}

/// 0 → 1 smoothly (C¹) over `[0, span]`.
pub fn smoothstep(x: f64, span: f64) -> f64 {
    if span <= 0.0 {
        return if x >= 0.0 { 1.0 } else { 0.0 };
    }
    let s = (x / span).clamp(0.0, 1.0);
    s * s * (3.0 - 2.0 * s)
}

impl Hand {
    /// Where the hand is at time `t` (position only; it holds the anchor's orientation).
    pub fn position(&self, t: f64) -> Vector3<f64> {
        match &self.motion {
            HandMotion::Circles { radius, period_s, ramp_s, shift, shift_at_s, shift_ramp_s } => {
                let rho = radius * smoothstep(t, *ramp_s);
                let ph = std::f64::consts::TAU * t / period_s;
                let c = shift * smoothstep(t - shift_at_s, *shift_ramp_s);
                self.anchor.p + c + Vector3::new(rho * ph.cos(), rho * ph.sin(), 0.0)
            }
            HandMotion::Hold { offset } | HandMotion::Live { offset } => self.anchor.p + offset,
            HandMotion::Force { .. } => self.anchor.p,
        }
    }

    /// Move a live hand's target to `anchor + offset` (base frame), clamped to
    /// [`LIVE_REACH_M`] per axis; the offset applied. A scripted hand ignores it (`None`).
    pub fn set_live(&mut self, offset: Vector3<f64>) -> Option<Vector3<f64>> {
        match &mut self.motion {
            HandMotion::Live { offset: o } => {
                *o = offset.map(|x| if x.is_finite() { x.clamp(-LIVE_REACH_M, LIVE_REACH_M) } else { 0.0 });
                Some(*o)
            }
            _ => None,
        }
    }

    /// The hand has let go at `t`.
    pub fn released(&self, t: f64) -> bool {
        self.releases.iter().any(|[off, on]| t >= *off && t < *on)
    }

    /// The hand's target at `t`: the script, or on the way back to it from where the hand took
    /// the arm again.
    fn target(&self, t: f64) -> Vector3<f64> {
        let script = self.position(t);
        let regrasped = self.regrasped.borrow();
        // from the release on (so that the target is continuous where the hand takes the arm)
        for (i, [off, on]) in self.releases.iter().enumerate().rev() {
            if t >= *off {
                return match regrasped.get(i).copied().flatten() {
                    Some(p) => p + (script - p) * smoothstep(t - on, REGRASP_S),
                    None => script,
                };
            }
        }
        script
    }

    /// The wrench the hand applies to the tool at time `t` (none while it has let go).
    pub fn wrench(&self, t: f64, tool: &Pose, twist: &Twist) -> Vector6<f64> {
        if self.released(t) {
            return Vector6::zeros();
        }
        if let Some(i) = self.releases.iter().rposition(|[_, on]| t >= *on) {
            let mut r = self.regrasped.borrow_mut();
            if r.len() < self.releases.len() {
                r.resize(self.releases.len(), None);
            }
            r[i].get_or_insert(tool.p);
        }
        if let HandMotion::Force { force, ramp_s } = &self.motion {
            let f = force * smoothstep(t, *ramp_s);
            return Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0);
        }
        let h = 1e-4;
        let target = self.target(t);
        let v_target = (self.target(t + h) - self.target(t - h)) / (2.0 * h);
        let g = &self.grasp;
        let f = (target - tool.p) * g.k_lin + (v_target - twist.v) * g.d_lin;
        let m = rotation_vector(&(self.anchor.r * tool.r.inverse())) * g.k_rot - twist.w * g.d_rot;
        Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
    }
}

/// A rigid object: the half-space behind a plane through `point` with outward `normal`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Object {
    /// A point on the surface and the outward normal (toward free space), base frame.
    pub point: [f64; 3],
    pub normal: [f64; 3],
    /// Contact stiffness N/m and damping N·s/m (damping only pushes, never pulls).
    pub stiffness: f64,
    pub damping: f64,
}

impl Default for Object {
    fn default() -> Self {
        Self { point: [0.70, -0.188, -0.1], normal: [-1.0, 0.0, 0.0], stiffness: 5000.0, damping: 20.0 }
    }
}

impl Object {
    /// Keys are named as `object.<key>`.
    pub fn validate(&self) -> Result<(), itasc::Invalid> {
        let n = Vector3::from(self.normal);
        if !(n.norm() > 1e-9 && n.iter().all(|v| v.is_finite())) {
            return Err(itasc::Invalid::new("object.normal", format!("{:?} is not a direction", self.normal)));
        }
        if !self.point.iter().all(|v| v.is_finite()) {
            return Err(itasc::Invalid::new("object.point", format!("must be finite, got {:?}", self.point)));
        }
        itasc::invalid::non_negative("object.stiffness", self.stiffness)?;
        itasc::invalid::non_negative("object.damping", self.damping)
    }

    /// Penetration depth of `p` (positive inside).
    pub fn penetration(&self, p: &Vector3<f64>) -> f64 {
        let n = Vector3::from(self.normal).normalize();
        (Vector3::from(self.point) - p).dot(&n)
    }

    pub fn wrench(&self, tool: &Pose, twist: &Twist) -> Vector6<f64> {
        let n = Vector3::from(self.normal).normalize();
        let depth = self.penetration(&tool.p);
        if depth <= 0.0 {
            return Vector6::zeros();
        }
        let push = (self.stiffness * depth - self.damping * twist.v.dot(&n)).max(0.0);
        let f = n * push;
        Vector6::new(f.x, f.y, f.z, 0.0, 0.0, 0.0)
    }
}

/// Everything that pushes on one arm.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct World {
    pub hand: Option<Hand>,
    pub object: Option<Object>,
}

/// The world's wrenches on the tool at one instant, kept apart for the traces.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct WorldWrench {
    pub hand: Vector6<f64>,
    pub contact: Vector6<f64>,
}

impl WorldWrench {
    pub fn total(&self) -> Vector6<f64> {
        self.hand + self.contact
    }
}

impl World {
    pub fn is_empty(&self) -> bool {
        self.hand.is_none() && self.object.is_none()
    }

    pub fn wrench(&self, t: f64, tool: &Pose, twist: &Twist) -> WorldWrench {
        WorldWrench {
            hand: self.hand.as_ref().map_or(Vector6::zeros(), |h| h.wrench(t, tool, twist)),
            contact: self.object.as_ref().map_or(Vector6::zeros(), |o| o.wrench(tool, twist)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_live_hand_pulls_toward_its_clamped_target_and_a_script_ignores_it() {
        let anchor = Pose::from_translation(Vector3::new(0.6, 0.2, 0.0));
        let mut h = Hand::new(HandGrasp::default(), HandMotion::Live { offset: Vector3::zeros() }, anchor, vec![]);
        assert_eq!(h.set_live(Vector3::new(0.05, 0.0, 9.0)), Some(Vector3::new(0.05, 0.0, LIVE_REACH_M)));
        let w = h.wrench(1.0, &anchor, &Twist::zero());
        assert!((w[0] - 0.05 * 600.0).abs() < 1e-9 && (w[2] - LIVE_REACH_M * 600.0).abs() < 1e-9, "{w:?}");
        assert_eq!(h.set_live(Vector3::new(f64::NAN, 0.0, 0.0)), Some(Vector3::zeros()));
        let mut s = Hand::new(HandGrasp::default(), HandMotion::Hold { offset: Vector3::zeros() }, anchor, vec![]);
        assert_eq!(s.set_live(Vector3::x()), None);
    }

    #[test]
    fn contact_is_unilateral() {
        let o = Object { point: [0.5, 0.0, 0.0], normal: [-1.0, 0.0, 0.0], stiffness: 1000.0, damping: 0.0 };
        let free = Pose::from_translation(Vector3::new(0.49, 0.0, 0.0));
        assert_eq!(o.wrench(&free, &Twist::zero()), Vector6::zeros());
        let inside = Pose::from_translation(Vector3::new(0.51, 0.0, 0.0));
        let w = o.wrench(&inside, &Twist::zero());
        assert!((w[0] + 10.0).abs() < 1e-9, "{w:?}");
        // leaving fast: damping may reduce the push but never pull
        let leaving = Twist { v: Vector3::new(-10.0, 0.0, 0.0), w: Vector3::zeros() };
        let o2 = Object { damping: 100.0, ..o };
        assert!(o2.wrench(&inside, &leaving)[0] <= 0.0);
    }

    #[test]
    fn circles_start_at_anchor_and_reach_radius() {
        let hand = Hand {
            grasp: HandGrasp::default(),
            motion: HandMotion::Circles {
                radius: 0.05,
                period_s: 8.0,
                ramp_s: 2.0,
                shift: Vector3::new(0.1, 0.0, 0.0),
                shift_at_s: 30.0,
                shift_ramp_s: 2.0,
            },
            anchor: Pose::from_translation(Vector3::new(0.6, -0.2, 0.0)),
            releases: Vec::new(),
            regrasped: Default::default(),
        };
        assert!((hand.position(0.0) - hand.anchor.p).norm() < 1e-12);
        assert!((hand.position(50.0) - hand.anchor.p).norm() > 0.05, "centre shifted forward");
        let r: f64 = (100..180).map(|k| (hand.position(k as f64 * 0.1) - hand.anchor.p).norm()).fold(0.0, f64::max);
        assert!((r - 0.05).abs() < 1e-9, "circle radius {r}");
        assert!((hand.position(40.0).z - hand.anchor.p.z).abs() < 1e-12);
    }

    #[test]
    fn a_released_hand_pushes_nothing_and_takes_the_arm_where_it_is() {
        let anchor = Pose::from_translation(Vector3::new(0.6, -0.2, 0.0));
        let motion = HandMotion::Hold { offset: Vector3::new(0.05, 0.0, 0.0) };
        let hand = Hand::new(HandGrasp::default(), motion, anchor, vec![[1.0, 2.0]]);
        let at = |x: f64| Pose::from_translation(Vector3::new(x, -0.2, 0.0));
        let still = Twist::zero();
        assert!(hand.wrench(0.5, &at(0.6), &still)[0] > 20.0, "held: pulled toward the hold");
        assert!(hand.released(1.5) && hand.wrench(1.5, &at(0.6), &still).norm() == 0.0);
        // taken again where the arm rests: no pull at first, then back to the script over REGRASP_S
        assert!(hand.wrench(2.0, &at(0.62), &still).norm() < 1e-4);
        let later = hand.wrench(2.0 + REGRASP_S, &at(0.62), &still)[0];
        assert!((later - 600.0 * 0.03).abs() < 1e-4, "{later}");
    }
}
