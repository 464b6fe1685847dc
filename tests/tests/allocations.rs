//! After warm-up, the controller step and the station node's tick allocate nothing: counted by a
//! global allocator that tallies this thread's allocations, around exactly those calls, on the
//! real rig on the harness's own pair loop (the teleoperation scenario's stations and arms, loops a + b on the master,
//! a + b + c on the fixture's slave, loop f on a force-limited slave), in virtual time.

use protocol::JointInterface;
use setup::{Scenario, TeleopConfig};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;
static TRACE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded to the system allocator unchanged; the counter is a
// thread-local Cell (no allocation, no lock).
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        tally();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        tally();
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        tally();
        unsafe { System.realloc(p, l, n) }
    }
}

fn tally() {
    // try_with: the thread-locals may already be gone while a thread exits
    let _ = COUNTING.try_with(|c| {
        if c.get() {
            let _ = COUNT.try_with(|n| n.set(n.get() + 1));
            if TRACE.load(std::sync::atomic::Ordering::Relaxed) {
                c.set(false);
                eprintln!("{}", std::backtrace::Backtrace::force_capture());
                std::process::exit(3);
            }
        }
    });
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Allocations made by `f` on this thread.
fn allocations<R>(f: impl FnOnce() -> R) -> (R, u64) {
    COUNT.with(|n| n.set(0));
    COUNTING.with(|c| c.set(true));
    let r = f();
    COUNTING.with(|c| c.set(false));
    (r, COUNT.with(|n| n.get()))
}

thread_local! {
    static TICKING: Cell<bool> = const { Cell::new(false) };
    static IN_TICKS: Cell<u64> = const { Cell::new(0) };
}

/// The harness's wrap around each station tick: count its allocations while `TICKING`.
fn counted(f: &mut dyn FnMut()) {
    if TICKING.with(|c| c.get()) {
        let n = allocations(f).1;
        IN_TICKS.with(|c| c.set(c.get() + n));
    } else {
        f()
    }
}

/// Run `scenario` for `seconds` of virtual time at `rate_hz` on the harness's own pair loop;
/// returns the allocations counted in the node ticks and the controller steps after the first
/// `warm_s`, and the periods counted.
fn run(scenario: Scenario, set: &[&str], rate_hz: f64, seconds: f64, warm_s: f64) -> (u64, u64, u64) {
    TRACE.store(std::env::var_os("ALLOC_TRACE").is_some(), std::sync::atomic::Ordering::Relaxed);
    let mut cfg = TeleopConfig { rate_hz, ..Default::default() };
    cfg.arm.interface_hz = rate_hz;
    for s in set {
        cfg = cfg.with_set(s).unwrap();
    }
    scenario.adjust(&mut cfg);
    let rig = setup::rig::build(scenario, &cfg).unwrap();
    let mut pair = setup::harness::Pair::new(rig, 0.0);
    pair.wrap = counted;
    IN_TICKS.with(|c| c.set(0));
    let (mut in_steps, mut ticks) = (0, 0);
    let dt = 1.0 / rate_hz;
    let mut out = None;
    let mut us = Vec::with_capacity(2);
    for k in 0..(seconds * rate_hz) as u64 {
        let t = k as f64 * dt;
        let counted = t >= warm_s;
        TICKING.with(|c| c.set(counted));
        us.clear();
        pair.step(t, None, false, &mut us);
        TICKING.with(|c| c.set(false));
        if let Some((slave, arm)) = pair.rig.slave.as_mut() {
            // the controller step alone, on the slave's own state
            let meas = arm.read();
            let st = &slave.station;
            let m = meas.as_ref().unwrap().0.clone();
            let (qr, qr_dot) = (nalgebra::DVector::from_vec(m.qr), nalgebra::DVector::from_vec(m.qr_dot));
            let peer = Some((st.o2(), itasc::Twist::zero()));
            let inp = itasc::ControllerInput {
                q: &st.robot.q,
                qr: &qr,
                qr_dot: &qr_dot,
                peer,
                tau_ext: None,
                tau_loop_b: None,
                dt,
            };
            let o = out.get_or_insert_with(|| st.controller.step(&inp));
            if counted {
                in_steps += allocations(|| st.controller.step_into(&inp, o)).1;
            }
        }
        if counted {
            ticks += 1;
        }
    }
    (IN_TICKS.with(|c| c.get()), in_steps, ticks)
}

#[test]
fn the_counter_sees_an_allocation() {
    let (v, n) = allocations(|| std::hint::black_box(vec![1.0f64; 7]));
    assert_eq!((v.len(), n), (7, 1), "the counting allocator counts");
}

#[test]
fn teleop_ticks_and_steps_allocate_nothing_after_warm_up() {
    // through the contact (30 s) at 100 Hz; at 1 kHz a shorter stretch of the circles
    for (rate, seconds, warm) in [(100.0, 34.0, 1.0), (1000.0, 4.0, 1.0)] {
        let (ticks, steps, n) = run(Scenario::Teleop, &[], rate, seconds, warm);
        eprintln!("teleop {rate} Hz: {n} ticks, {ticks} allocations in ticks, {steps} in controller steps");
        assert!(n > 2000, "{n} ticks counted");
        assert_eq!((ticks, steps), (0, 0), "allocations after warm-up at {rate} Hz");
    }
}

#[test]
fn fixture_and_force_limit_allocate_nothing_after_warm_up() {
    let (ticks, steps, n) = run(Scenario::Fixture, &[], 100.0, 10.0, 1.0);
    assert!(n > 800);
    assert_eq!((ticks, steps), (0, 0), "fixture (17 rows on the slave)");
    let (ticks, steps, n) = run(Scenario::ForceLimit, &[], 100.0, 10.0, 1.0);
    assert!(n > 800);
    assert_eq!((ticks, steps), (0, 0), "force limit (loop f's row)");
    // a threshold above every singular value: the damped eigen path on every step
    let (ticks, steps, n) = run(Scenario::Teleop, &["solver.sigma_threshold=10"], 100.0, 6.0, 1.0);
    assert!(n > 400);
    assert_eq!((ticks, steps), (0, 0), "the eigen path (near a singularity)");
    // loops b and f on the momentum observer: the blend, the damping share, the world admittance
    let obs = ["loops.b.wrench=observer", "loops.f.wrench=observer"];
    let (ticks, steps, n) = run(Scenario::ForceLimit, &obs, 100.0, 10.0, 1.0);
    assert!(n > 800);
    assert_eq!((ticks, steps), (0, 0), "loops b and f on the observer");
}

/// The momentum observer as a station holds it (`itasc::observer::ArmObserver`, with the joint
/// controller's law between samples) allocates nothing per update after its first.
#[test]
fn the_momentum_observer_allocates_nothing() {
    let model = itasc::pr2::arm(itasc::pr2::Side::Left);
    let kq = nalgebra::DVector::from_element(7, 50.0);
    let scales = itasc::observer::ModelScales { mass: 1.1, inertia: 0.9, damping: 1.3 };
    let mut obs = itasc::observer::ArmObserver::new(&model, scales, 100.0).with_joint_gains(&kq);
    let q = nalgebra::DVector::from_column_slice(&[0.5, 0.3, 0.5, -1.6, 0.0, -0.6, 0.0]);
    let qd = nalgebra::DVector::from_element(7, 0.1);
    let tau = nalgebra::DVector::from_element(7, 0.5);
    let step = nalgebra::DVector::from_element(7, 1e-3);
    obs.update(&q, &qd, &tau, 0.01, None);
    let (_, n) = allocations(|| {
        for _ in 0..100 {
            std::hint::black_box(obs.update(&q, &qd, &tau, 0.01, Some((0.5, &step))));
        }
    });
    assert_eq!(n, 0, "allocations in 100 observer updates");
}
