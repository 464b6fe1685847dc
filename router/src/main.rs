//! `teleop-router`: a site's zenoh router (see `realtime::router`).

fn main() -> anyhow::Result<()> {
    realtime::router::router_main()
}
