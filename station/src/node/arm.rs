//! The node's side of the arm: its joint gains, the newest measurement as vectors (a tick
//! reuses them), which measurement was stepped on last, and the setpoints sent.

use nalgebra::DVector;
use protocol::{JointMeasurement, JointSetpoint};

#[derive(Debug, Clone)]
pub(super) struct Arm {
    /// The arm's joint position gains (the joint controller's force at the tool).
    pub kq: DVector<f64>,
    pub qr: DVector<f64>,
    pub qr_dot: DVector<f64>,
    pub tau: DVector<f64>,
    /// The measurement stepped on last: its sequence number and stamp.
    pub last_meas: Option<(u64, f64)>,
    /// When the last setpoint was sent (this node's clock: the arm took it then).
    pub last_setpoint_t: f64,
    pub setpoint_seq: u64,
    /// A setpoint buffer handed back by the driver, or withheld.
    spare: Option<JointSetpoint>,
}

impl Arm {
    pub fn new(kq: &[f64]) -> Self {
        let dof = kq.len();
        Self {
            kq: DVector::from_column_slice(kq),
            qr: DVector::zeros(dof),
            qr_dot: DVector::zeros(dof),
            tau: DVector::zeros(dof),
            last_meas: None,
            last_setpoint_t: 0.0,
            setpoint_seq: 0,
            spare: None,
        }
    }

    /// A measurement `age` s after its arrival is fresh within `timeout` and with the arm's
    /// joint count.
    pub fn fresh(&self, m: &JointMeasurement, age: f64, timeout: f64) -> bool {
        let dof = self.kq.len();
        age <= timeout && m.qr.len() == dof && m.tau.len() == dof
    }

    /// Not the one stepped on last (every new sequence number is stepped, even two bunched).
    pub fn is_new(&self, m: &JointMeasurement) -> bool {
        self.last_meas.is_none_or(|(s, _)| m.seq != s)
    }

    /// Copy a fresh measurement into the vectors.
    pub fn take(&mut self, m: &JointMeasurement) {
        self.qr.copy_from_slice(&m.qr);
        self.qr_dot.copy_from_slice(&m.qr_dot);
        self.tau.copy_from_slice(&m.tau);
    }

    /// For `m`, with the station's period `period`: the time since the last measurement's stamp
    /// (unclamped: the observer's), the step's `dt` (clamped to [0.25, 2] periods, so a stall is
    /// no jump), and where in that time the last setpoint reached the arm (a fraction).
    pub fn periods(&self, m: &JointMeasurement, period: f64) -> (f64, f64, f64) {
        let dt_meas = self.last_meas.map_or(0.0, |(_, tm)| m.t - tm);
        let dt = if self.last_meas.is_some() { dt_meas.clamp(0.25 * period, 2.0 * period) } else { period };
        let phi = self.last_meas.map_or(0.0, |(_, tm)| (self.last_setpoint_t - tm) / dt_meas.max(1e-9));
        (dt_meas, dt, phi)
    }

    /// The setpoint `q` for the measurement stamped `t_meas`, sent at `now`.
    pub fn setpoint(&mut self, now: f64, t_meas: f64, q: &[f64]) -> JointSetpoint {
        self.setpoint_seq += 1;
        let mut sp = self.spare.take().unwrap_or_else(|| JointSetpoint {
            seq: 0,
            t_send: 0.0,
            t_meas: 0.0,
            q: Vec::with_capacity(q.len()),
        });
        sp.seq = self.setpoint_seq;
        sp.t_send = now;
        self.last_setpoint_t = now;
        sp.t_meas = t_meas;
        sp.q.clear();
        sp.q.extend_from_slice(q);
        sp
    }

    /// Keep a setpoint buffer for the next one.
    pub fn spare(&mut self, sp: JointSetpoint) {
        self.spare = Some(sp);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meas(seq: u64, t: f64, n: usize) -> JointMeasurement {
        JointMeasurement { seq, t, qr: vec![0.0; n], qr_dot: vec![0.0; n], tau: vec![0.0; n] }
    }

    #[test]
    fn fresh_is_recent_and_the_arms_size() {
        let a = Arm::new(&[1.0; 7]);
        assert!(a.fresh(&meas(1, 0.0, 7), 0.1, 0.1));
        assert!(!a.fresh(&meas(1, 0.0, 7), 0.1 + 1e-9, 0.1), "older than the timeout");
        assert!(!a.fresh(&meas(1, 0.0, 6), 0.0, 0.1), "another joint count");
    }

    #[test]
    fn each_sequence_number_is_new_once() {
        let mut a = Arm::new(&[1.0; 7]);
        assert!(a.is_new(&meas(1, 0.0, 7)));
        a.last_meas = Some((1, 0.0));
        assert!(!a.is_new(&meas(1, 0.0, 7)));
        assert!(a.is_new(&meas(2, 0.0, 7)), "bunched, with the same stamp: still new");
    }

    #[test]
    fn the_step_is_clamped_the_observers_time_is_not() {
        let mut a = Arm::new(&[1.0; 7]);
        assert_eq!(a.periods(&meas(1, 5.0, 7), 0.01), (0.0, 0.01, 0.0), "the first: one period");
        a.last_meas = Some((1, 1.0));
        a.last_setpoint_t = 1.002;
        let (dt_meas, dt, phi) = a.periods(&meas(2, 1.5, 7), 0.01);
        assert_eq!((dt_meas, dt), (0.5, 0.02), "a stall of 0.5 s steps two periods");
        assert!((phi - 0.004).abs() < 1e-12, "the setpoint reached the arm 2 ms into 0.5 s: {phi}");
        let (_, dt, _) = a.periods(&meas(3, 1.0001, 7), 0.01);
        assert_eq!(dt, 0.0025, "bunched: a quarter period");
    }

    #[test]
    fn setpoints_are_numbered_and_reuse_the_spare_buffer() {
        let mut a = Arm::new(&[1.0; 2]);
        let sp = a.setpoint(1.0, 0.99, &[0.1, 0.2]);
        assert_eq!((sp.seq, sp.t_send, sp.t_meas, sp.q.clone()), (1, 1.0, 0.99, vec![0.1, 0.2]));
        let ptr = sp.q.as_ptr();
        a.spare(sp);
        let sp = a.setpoint(1.01, 1.0, &[0.3, 0.4]);
        assert_eq!((sp.seq, sp.q.as_ptr(), a.last_setpoint_t), (2, ptr, 1.01));
    }
}
