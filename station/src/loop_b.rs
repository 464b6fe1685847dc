//! Loop b (backdrivability) as the station owns it: which of the controller's loops it is, the
//! wrench estimate and feed-forward it was configured with, and the two changes anything else
//! may make to it, each a named call: read the observer's blend instead (the delay layer's
//! choice, `crate::delay`), and scale the feed-forward (the station port's, `crate::passivity`).
//! Nothing else writes loop b's gain or source.

use itasc::controller::{Controller, ControllerOutput, LoopReport};
use itasc::{Gain, Source, WrenchEstimate};

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopB {
    /// Its place in the controller's stack.
    index: usize,
    /// As configured (`loops.b.wrench`, `loops.b.feed_forward`).
    wrench: WrenchEstimate,
    feed_forward: f64,
    /// Switched to the observer's blend by [`LoopB::read_observer`].
    switched: bool,
}

impl LoopB {
    /// The controller's loop b: its admittance on the real tool (eq. 16), the loop that makes the
    /// simulated robot backdrivable. Identified by what it is, not by a name.
    pub fn of(controller: &Controller) -> Option<Self> {
        controller.loops.iter().enumerate().find_map(|(index, l)| match (&l.source, &l.gain) {
            (Source::Real, Gain::Admittance { wrench, .. }) => {
                Some(Self { index, wrench: *wrench, feed_forward: l.feed_forward, switched: false })
            }
            _ => None,
        })
    }

    /// Read the observer's blend as the wrench estimate (`yes`), or the configured one again.
    pub fn read_observer(&mut self, controller: &mut Controller, yes: bool) {
        if yes == self.switched {
            return;
        }
        self.switched = yes;
        let wrench = if yes { WrenchEstimate::Observer } else { self.wrench };
        if let Gain::Admittance { wrench: w, .. } = &mut controller.loops[self.index].gain {
            *w = wrench;
        }
    }

    /// Whether loop b acts on the observer's wrench now (configured so, or switched there).
    pub fn reads_observer(&self) -> bool {
        self.switched || self.wrench == WrenchEstimate::Observer
    }

    /// The configured feed-forward times `scale` (1: whole).
    pub fn scale_feed_forward(&self, controller: &mut Controller, scale: f64) {
        controller.loops[self.index].feed_forward = self.feed_forward * scale;
    }

    /// The configured feed-forward.
    pub fn feed_forward(&self) -> f64 {
        self.feed_forward
    }

    /// Loop b's report in a step's output.
    pub fn report<'a>(&self, out: &'a ControllerOutput) -> &'a LoopReport {
        &out.loops[self.index]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Loops;
    use itasc::solver::SolverConfig;
    use nalgebra::DVector;

    fn controller(loops: Vec<itasc::LoopSpec>) -> Controller {
        let model = itasc::pr2::arm(itasc::pr2::Side::Right);
        let n = model.dof();
        Controller {
            model,
            loops,
            kq: DVector::from_element(n, 100.0),
            solver: SolverConfig::default(),
            force_limit: None,
        }
    }

    #[test]
    fn found_by_what_it_is_wherever_it_stands() {
        let cfg = Loops::default();
        // the master of Fig. 4 has loop b alone, first; paired, second
        for (loops, at) in [(vec![cfg.loop_b()], 0), (vec![cfg.loop_a(), cfg.loop_b()], 1)] {
            let c = controller(loops);
            let b = LoopB::of(&c).expect("loop b");
            assert_eq!(b.index, at);
        }
        assert!(LoopB::of(&controller(vec![cfg.loop_a()])).is_none(), "no admittance on the real tool: no loop b");
    }

    #[test]
    fn switched_to_the_observer_and_back_as_configured() {
        let cfg = Loops::default();
        let mut c = controller(vec![cfg.loop_a(), cfg.loop_b()]);
        let mut b = LoopB::of(&c).unwrap();
        let configured = b.wrench;
        assert_ne!(configured, WrenchEstimate::Observer, "the default reads the joint torque");
        let wrench = |c: &Controller| match c.loops[1].gain {
            Gain::Admittance { wrench, .. } => wrench,
            Gain::Fixed(_) => unreachable!("loop b is an admittance"),
        };
        assert!(!b.reads_observer());
        b.read_observer(&mut c, true);
        assert_eq!(wrench(&c), WrenchEstimate::Observer);
        assert!(b.reads_observer());
        b.read_observer(&mut c, false);
        assert_eq!(wrench(&c), configured);
        assert!(!b.reads_observer());
        // loop a untouched
        assert_eq!(c.loops[0], cfg.loop_a());
    }

    #[test]
    fn feed_forward_scaled_from_the_configured_one() {
        let cfg = Loops::default();
        let mut c = controller(vec![cfg.loop_b()]);
        let b = LoopB::of(&c).unwrap();
        let ff = cfg.loop_b().feed_forward;
        b.scale_feed_forward(&mut c, 0.5);
        b.scale_feed_forward(&mut c, 0.5);
        assert_eq!(c.loops[0].feed_forward, 0.5 * ff, "scaled from the configured value, not compounded");
        b.scale_feed_forward(&mut c, 1.0);
        assert_eq!(c.loops[0].feed_forward, ff);
    }
}
