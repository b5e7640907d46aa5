//! Writes a nav2-style occupancy-grid map of a 40 x 24 m depot (issue
//! 42's second real map: docks, staging lanes, rooms, a wall at 30
//! degrees, jagged walls; the generator is tests/all/common/depot.rs,
//! shared with the tests): a ROS map_server YAML and an 8-bit PGM at 0.1 m
//! per pixel. For BENCHMARKS.md:
//!
//! ```text
//! cargo run --release --example make_depot -- DIR
//! cargo run --release -- optimize DIR/depot.yaml --placement border --objective projected --target 0.9 --landmarks 4..40
//! ```

#[path = "../tests/all/common/depot.rs"]
mod depot;

fn main() -> std::io::Result<()> {
    let dir = std::env::args().nth(1).map_or_else(
        || std::path::PathBuf::from("out/depot"),
        std::path::PathBuf::from,
    );
    let yaml = depot::write(&dir)?;
    println!("wrote {}", yaml.display());
    Ok(())
}
