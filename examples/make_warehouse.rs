//! Writes the synthetic warehouse map shipped in scenes/maps/ (a ROS
//! map_server YAML file and an 8-bit PGM) and the scene that uses it,
//! scenes/warehouse.toml. Deterministic: the same files on every run.
//!
//! A 30 x 15 m hall at 0.05 m per pixel (600 x 300 pixels): outer walls,
//! two blocks of racks (faces seen, insides unknown, as a laser sees a
//! rack), pillars, a loading dock of three bays in the south wall, speckle
//! noise and rough wall faces, and an unknown band behind the north-east
//! racks that the robot never scanned, as a SLAM map has.
//!
//! ```text
//! cargo run --example make_warehouse            # writes into scenes/
//! cargo run --example make_warehouse -- DIR     # writes into DIR
//! ```

use locspace::optimize::Rng;
use std::path::PathBuf;

const RES: f64 = 0.05;
const W: usize = 600;
const H: usize = 300;
/// Map frame of the lower-left pixel: the hall's corner is not the origin.
const ORIGIN: [f64; 2] = [-1.0, -0.5];
/// Grey values as map_saver writes them.
const FREE: u8 = 254;
const OCCUPIED: u8 = 0;
const UNKNOWN: u8 = 205;

/// The map, row 0 at the bottom while drawing (flipped when written).
struct Map(Vec<u8>);

impl Map {
    /// Pixel column (or row from the bottom) of a map-frame coordinate.
    fn px(v: f64, o: f64) -> usize {
        (((v - o) / RES).round().max(0.0) as usize).min(W.max(H))
    }

    /// Fills the map-frame rectangle [x0, x1] x [y0, y1].
    fn rect(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, v: u8) {
        let (c0, c1) = (Self::px(x0, ORIGIN[0]), Self::px(x1, ORIGIN[0]).min(W));
        let (r0, r1) = (Self::px(y0, ORIGIN[1]), Self::px(y1, ORIGIN[1]).min(H));
        for y in r0..r1 {
            for x in c0..c1 {
                self.0[y * W + x] = v;
            }
        }
    }

    fn get(&self, x: usize, y: usize) -> u8 {
        self.0[y * W + x]
    }

    fn set(&mut self, x: usize, y: usize, v: u8) {
        self.0[y * W + x] = v;
    }
}

/// Racks: (x0, y0, x1, y1) in metres; a 0.1 m face, unknown inside.
const RACKS: [[f64; 4]; 6] = [
    [3.0, 3.0, 15.0, 3.9],
    [3.0, 5.6, 15.0, 6.5],
    [3.0, 8.2, 15.0, 9.1],
    [3.0, 10.8, 15.0, 11.7],
    [18.5, 5.0, 27.0, 5.9],
    [18.5, 8.5, 27.0, 9.4],
];

/// Pillars: centres, 0.4 m square.
const PILLARS: [[f64; 2]; 6] = [
    [1.5, 7.0],
    [16.8, 4.5],
    [16.8, 10.0],
    [22.0, 3.2],
    [22.0, 11.2],
    [28.0, 7.2],
];

/// Noise stays 0.25 m away from the landmarks, which sit on clean faces.
fn near_landmark(x: usize, y: usize) -> bool {
    let p = [
        ORIGIN[0] + (x as f64 + 0.5) * RES,
        ORIGIN[1] + (y as f64 + 0.5) * RES,
    ];
    LANDMARKS
        .iter()
        .any(|&(_, lx, ly)| (p[0] - lx).hypot(p[1] - ly) < 0.25)
}

fn draw() -> Map {
    let mut m = Map(vec![UNKNOWN; W * H]);
    // The hall: walls 0.2 m thick around [0, 29] x [0, 14]; the dock's
    // south wall is 1 m further north, with three bays reaching back.
    m.rect(-0.2, -0.2, 29.2, 14.2, OCCUPIED);
    m.rect(0.0, 0.0, 29.0, 14.0, FREE);
    m.rect(18.0, -0.2, 29.2, 1.0, OCCUPIED);
    for k in 0..3 {
        let x = 18.8 + k as f64 * 3.4;
        m.rect(x, 0.0, x + 2.4, 1.0, FREE);
        // Dock bumpers at the bay's mouth.
        m.rect(x, 0.9, x + 0.3, 1.1, OCCUPIED);
        m.rect(x + 2.1, 0.9, x + 2.4, 1.1, OCCUPIED);
    }
    for [x0, y0, x1, y1] in RACKS {
        m.rect(x0, y0, x1, y1, OCCUPIED);
        m.rect(x0 + 0.1, y0 + 0.1, x1 - 0.1, y1 - 0.1, UNKNOWN);
    }
    for [x, y] in PILLARS {
        m.rect(x - 0.2, y - 0.2, x + 0.2, y + 0.2, OCCUPIED);
    }
    // Never scanned: behind the north-east racks, along the north wall.
    m.rect(18.5, 12.6, 28.5, 13.5, UNKNOWN);
    let mut rng = Rng::new(20240917);
    // Rough wall faces: free pixels along walls grown into the wall, some
    // touching it only at a corner, as laser scans leave them.
    let snapshot = Map(m.0.clone());
    for y in 1..H - 1 {
        for x in 1..W - 1 {
            if snapshot.get(x, y) != FREE || near_landmark(x, y) {
                continue;
            }
            let by_wall = [
                (1i64, 0i64),
                (0, 1),
                (-1, 0),
                (0, -1),
                (1, 1),
                (-1, -1),
                (1, -1),
                (-1, 1),
            ]
            .iter()
            .any(|&(dx, dy)| {
                snapshot.get((x as i64 + dx) as usize, (y as i64 + dy) as usize) == OCCUPIED
            });
            if by_wall && rng.below(40) == 0 {
                m.set(x, y, OCCUPIED);
            }
        }
    }
    // Speckle: lone occupied and unknown pixels on the floor.
    for k in 0..160 {
        let (x, y) = (1 + rng.below(W - 2), 1 + rng.below(H - 2));
        if m.get(x, y) == FREE && !near_landmark(x, y) {
            m.set(x, y, if k % 4 == 0 { UNKNOWN } else { OCCUPIED });
        }
    }
    m
}

/// Landmarks on walls (map frame): rack ends and faces, pillar faces,
/// the hall's corners and the dock.
const LANDMARKS: [(&str, f64, f64); 12] = [
    ("rack1_west", 3.0, 3.45),
    ("rack2_east", 15.0, 6.05),
    ("rack3_west", 3.0, 8.65),
    ("rack4_east", 15.0, 11.25),
    ("rack5_south", 22.75, 5.0),
    ("rack6_north", 22.75, 9.4),
    ("pillar_w", 1.7, 7.0),
    ("pillar_c_s", 16.8, 4.3),
    ("pillar_c_n", 16.8, 10.2),
    ("pillar_e", 27.8, 7.2),
    ("pillar_dock", 22.0, 3.0),
    ("pillar_ne", 22.0, 11.4),
];

fn scene_toml() -> String {
    let mut s = String::from(
        "# A synthetic warehouse (30 x 15 m at 0.05 m), generated by\n\
         # `cargo run --example make_warehouse`: racks, pillars, a loading dock,\n\
         # speckle noise and an unknown band, as a SLAM map has.\n\
         name = \"Warehouse (synthetic occupancy-grid map)\"\n\n\
         [workspace]\n\
         map = \"maps/warehouse.yaml\"\n\
         unknown = \"obstacle\"\n\n\
         [sensor]\n\
         range = 10.0\n\
         fov_deg = 180.0\n\
         min_landmarks = 2\n\n\
         [grid]\n\
         cell_size = 0.1\n\
         theta_step_deg = 5.0\n",
    );
    for (name, x, y) in LANDMARKS {
        s.push_str(&format!(
            "\n[[landmarks]]\nname = \"{name}\"\nx = {x:?}\ny = {y:?}\n"
        ));
    }
    s
}

fn main() -> std::io::Result<()> {
    let dir = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes"));
    std::fs::create_dir_all(dir.join("maps"))?;
    let m = draw();
    // Row 0 of the image is the top of the map.
    let mut top_first = Vec::with_capacity(W * H);
    for y in (0..H).rev() {
        top_first.extend_from_slice(&m.0[y * W..(y + 1) * W]);
    }
    let pgm = locspace::output::pgm(W, H, &top_first).map_err(std::io::Error::other)?;
    std::fs::write(dir.join("maps/warehouse.pgm"), pgm)?;
    let yaml = format!(
        "image: warehouse.pgm\nresolution: {RES}\norigin: [{:?}, {:?}, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n",
        ORIGIN[0], ORIGIN[1]
    );
    std::fs::write(dir.join("maps/warehouse.yaml"), yaml)?;
    std::fs::write(dir.join("warehouse.toml"), scene_toml())?;
    Ok(())
}
