//! Keep this machine's CPUs out of their idle states while a 1 kHz loop runs: the Linux PM QoS
//! request `/dev/cpu_dma_latency` (what `cyclictest` does). A halted CPU — on a virtual machine,
//! a vCPU the host has descheduled — takes hundreds of µs to wake, and every hop of a cycle
//! (the arm's deadline, zenoh's receive thread, the station's wake) pays it; with the request
//! held at 0 µs the idle loop polls instead of halting. It burns the idle time of every CPU, so
//! it is held only while the loop runs and released when the guard drops (the kernel drops it
//! when the file closes, also on a crash).

use std::fs::File;

/// The held request; dropping it releases it.
pub struct CpuLatency {
    _file: File,
    pub max_us: u32,
}

impl CpuLatency {
    /// Ask that no CPU take longer than `max_us` to leave idle. `None` (and a warning) where the
    /// request cannot be made (not Linux, no permission, as in an unprivileged container): the
    /// loop runs on with the CPUs free to sleep.
    pub fn hold(max_us: u32) -> Option<Self> {
        match Self::try_hold(max_us) {
            Ok(g) => {
                tracing::info!(max_us, "CPU idle latency held (/dev/cpu_dma_latency)");
                Some(g)
            }
            Err(e) => {
                tracing::warn!("cpu idle latency {max_us} us: /dev/cpu_dma_latency refused ({e}); CPUs may sleep");
                None
            }
        }
    }

    fn try_hold(max_us: u32) -> std::io::Result<Self> {
        use std::io::Write;
        let mut file = std::fs::OpenOptions::new().write(true).open("/dev/cpu_dma_latency")?;
        let v = i32::try_from(max_us).unwrap_or(i32::MAX);
        file.write_all(&v.to_ne_bytes())?;
        Ok(Self { _file: file, max_us })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The kernel's aggregate request (`/dev/cpu_dma_latency` reads back the value in force).
    fn in_force() -> Option<i32> {
        use std::io::Read;
        let mut b = [0u8; 4];
        std::fs::File::open("/dev/cpu_dma_latency").ok()?.read_exact(&mut b).ok()?;
        Some(i32::from_ne_bytes(b))
    }

    /// Held: the kernel has 0 µs in force; dropped: it is gone. Where the request is refused
    /// (no root, no Linux) `hold` says so and returns `None`, which the loops run on without.
    #[test]
    fn held_while_the_guard_lives() {
        let Some(before) = in_force() else {
            test_needs::not_judged("/dev/cpu_dma_latency cannot be read here");
            assert!(CpuLatency::hold(0).is_none() || in_force().is_none());
            return;
        };
        let Some(g) = CpuLatency::hold(0) else {
            test_needs::not_judged("the latency request is refused here (not root)");
            return;
        };
        assert_eq!(in_force(), Some(0));
        drop(g);
        // another process may hold its own request meanwhile; ours is gone
        assert!(in_force().is_some_and(|v| v == before || before == 0), "{:?} after, {before} before", in_force());
    }
}
