//! Virtual time against wall time: each scenario at its default duration, run three times in this
//! process; prints the wall time and the ratio (virtual seconds per wall second). A benchmark,
//! not a test: the machine is shared and noisy, so read the best of three.

use deploy::{RunRequest, Scenario};

fn main() {
    // `cargo bench` passes --bench; nothing else to parse
    let dir = std::env::temp_dir().join(format!("teleop-bench-{}", std::process::id()));
    println!("{:<11} {:>10} {:>12} {:>10}", "scenario", "virtual s", "wall s best", "ratio");
    for sc in [Scenario::Backdrive, Scenario::Teleop, Scenario::Fixture, Scenario::Stiffness] {
        let mut best = f64::INFINITY;
        let mut virt = 0.0;
        for k in 0..3 {
            let mut req = RunRequest::new(sc);
            req.out = Some(dir.join(format!("{}-{k}", sc.name())));
            let out = deploy::run(&req).expect("scenario runs");
            best = best.min(out.summary.timing.wall_s);
            virt = out.summary.duration_s;
        }
        println!("{:<11} {:>10.1} {:>12.3} {:>9.0}x", sc.name(), virt, best, virt / best);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
