//! `master-station`: the master's iTaSC controller and simulated robot as a process over Zenoh.

fn main() -> anyhow::Result<()> {
    realtime::cli::station_main("master-station", |cfg| {
        let model = itasc::pr2::try_arm(cfg.arm.side)?;
        Ok(master_station::build(model, &cfg.arm, &cfg.kq, &cfg.loops, cfg.solver.to_core(), cfg.teleop))
    })
}
