//! `slave-station`: the slave's iTaSC controller and simulated robot as a process over Zenoh
//! (`teleop_zenoh::station_loop` over the shared `station::StationNode`).

fn main() -> anyhow::Result<()> {
    teleop_zenoh::cli::station_main("slave-station", |cfg| {
        let model = cfg.arm.profile()?.model;
        Ok(station::roles::slave(model, &cfg.arm, (&cfg.kq, &cfg.kd), &cfg.loops, cfg.solver.to_core(), cfg.fixture))
    })
}
