//! `slave-station`: the slave's iTaSC controller and simulated robot as a process over Zenoh;
//! the loop is `realtime::station_loop` over the shared `station::StationNode`.

fn main() -> anyhow::Result<()> {
    realtime::cli::station_main("slave-station", |cfg| {
        let model = itasc::pr2::try_arm(cfg.arm.side)?;
        Ok(slave_station::build(model, &cfg.arm, &cfg.kq, &cfg.loops, cfg.solver.to_core(), cfg.fixture))
    })
}
