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
