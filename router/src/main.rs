//! `teleop-router`: a site's zenoh router (see `teleop_zenoh::router`).

fn main() -> anyhow::Result<()> {
    teleop_zenoh::router::router_main()
}
