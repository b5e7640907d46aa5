//! DESIGN.md section 6: every kind of bad scene is refused with a message
//! that names the file, the field and (where TOML gives it) the line, and
//! says what would be valid. One test per case; each checks the message.

use glam::DVec2;
use locspace::geometry::Workspace;
use locspace::scene::parse_scene;
use locspace::{Error, Scene, SceneOverrides};

const ORIGIN: &str = "bad.toml";

/// A valid scene; line numbers in the tests refer to it:
/// 3 outer, 4 holes, 6 range, 7 fov_deg, 8 min_landmarks, 10 resolution,
/// 11 theta_step_deg, 12 [[landmarks]], 13 x, 14 y.
const BASE: &str = r#"name = "test room"
[workspace]
outer = [[0, 0], [10, 0], [10, 10], [0, 10]]
holes = [[[4, 4], [6, 4], [6, 6], [4, 6]]]
[sensor]
range = 6.0
fov_deg = 90
min_landmarks = 2
[grid]
resolution = 32
theta_step_deg = 10
[[landmarks]]
x = 0.0
y = 5.0
"#;

/// BASE with the line starting with `key` replaced by `line`.
fn with(key: &str, line: &str) -> String {
    let mut found = false;
    let out: Vec<String> = BASE
        .lines()
        .map(|l| {
            if !found && l.starts_with(key) {
                found = true;
                line.to_string()
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "no line starts with {key}");
    out.join("\n") + "\n"
}

fn parse(text: &str) -> locspace::Result<Scene> {
    parse_scene(text, ORIGIN, &SceneOverrides::default())
}

/// The refusal's message; panics (failing the test) if the text is accepted.
fn refused(text: &str) -> String {
    match parse(text) {
        Ok(_) => panic!("accepted a bad scene:\n{text}"),
        Err(e) => e.to_string(),
    }
}

/// Asserts that `msg` holds every one of `parts`.
fn says(msg: &str, parts: &[&str]) {
    for p in parts {
        assert!(msg.contains(p), "message lacks {p:?}:\n{msg}");
    }
}

#[test]
fn base_scene_is_valid() {
    let s = parse(BASE).unwrap();
    assert_eq!(s.landmarks.len(), 1);
    assert_eq!(s.grid.layers(), 36);
}

#[test]
fn toml_syntax_error() {
    let m = refused(&with("fov_deg", "fov_deg = 90 90"));
    says(&m, &["bad.toml:7:", "not valid TOML", "column"]);
    let m = refused(&with(
        "outer",
        "outer = [[0, 0], [10, 0], [10, 10], [0, 10]",
    ));
    says(&m, &["bad.toml:", "not valid TOML", "expected"]);
}

#[test]
fn unknown_field_typo() {
    let m = refused(&with("fov_deg", "fov = 90"));
    says(
        &m,
        &["bad.toml:7:", "`sensor.fov`", "unknown field", "`fov_deg`"],
    );
    let m = refused(&(BASE.to_string() + "z = 1\n"));
    says(
        &m,
        &[
            "bad.toml:15:",
            "`landmarks[0].z`",
            "expected one of `x`, `y`, `name`",
        ],
    );
}

#[test]
fn wrong_type() {
    let m = refused(&with("fov_deg", "fov_deg = \"wide\""));
    says(
        &m,
        &["bad.toml:7:", "`sensor.fov_deg`", "expected a number"],
    );
    let m = refused(&with("resolution", "resolution = 32.5"));
    says(
        &m,
        &[
            "bad.toml:10:",
            "`grid.resolution`",
            "expected a whole number",
        ],
    );
    let t = "sensor = 3\n".to_string()
        + &BASE.replace(
            "[sensor]\nrange = 6.0\nfov_deg = 90\nmin_landmarks = 2\n",
            "",
        );
    let m = refused(&t);
    says(&m, &["bad.toml:1:", "`sensor`", "expected a table"]);
}

#[test]
fn missing_required_field() {
    let m = refused(&with("min_landmarks", ""));
    says(
        &m,
        &[
            "bad.toml:5:",
            "`sensor`",
            "missing field `min_landmarks`",
            "required",
        ],
    );
}

#[test]
fn outer_with_fewer_than_three_vertices() {
    let m = refused(&with("outer", "outer = [[0, 0], [10, 0]]"));
    says(
        &m,
        &[
            "bad.toml:3:",
            "`workspace.outer`",
            "2 vertices",
            "at least 3",
        ],
    );
}

#[test]
fn vertex_with_wrong_number_of_coordinates() {
    let m = refused(&with(
        "outer",
        "outer = [[0, 0], [10, 0, 3], [10, 10], [0, 10]]",
    ));
    says(
        &m,
        &[
            "bad.toml:3:",
            "`workspace.outer`",
            "vertex 1",
            "3 numbers",
            "[x, y]",
        ],
    );
}

#[test]
fn repeated_vertex() {
    // Vertex 3 revisits vertex 1, on line 7 of this text.
    let t = with(
        "outer",
        "outer = [\n  [0, 0],\n  [10, 0],\n  [10, 10],\n  [10, 0],\n  [0, 10],\n]",
    );
    let m = refused(&t);
    says(
        &m,
        &[
            "bad.toml:7:",
            "`workspace.outer`",
            "vertex 3",
            "repeats vertex 1",
            "remove",
        ],
    );
    let m = refused(&with(
        "outer",
        "outer = [[0, 0], [10, 0], [10, 0], [0, 10]]",
    ));
    says(&m, &["bad.toml:3:", "vertex 2", "repeats vertex 1"]);
}

#[test]
fn zero_area_polygon() {
    let m = refused(&with("outer", "outer = [[0, 0], [5, 5], [10, 10]]"));
    says(
        &m,
        &[
            "bad.toml:3:",
            "`workspace.outer`",
            "zero area",
            "encloses a region",
        ],
    );
}

#[test]
fn self_intersecting_outer() {
    let t = with(
        "outer",
        "outer = [\n  [0, 0],\n  [10, 10],\n  [10, 0],\n  [0, 10],\n]",
    );
    let m = refused(&t);
    says(
        &m,
        &[
            "bad.toml:6:",
            "`workspace.outer`",
            "edge 0",
            "edge 2",
            "not simple",
            "without crossings",
        ],
    );
}

#[test]
fn self_intersecting_hole() {
    let m = refused(&with("holes", "holes = [[[4, 4], [6, 6], [6, 4], [4, 6]]]"));
    says(&m, &["bad.toml:4:", "`workspace.holes[0]`", "not simple"]);
}

#[test]
fn hole_outside_outer() {
    let m = refused(&with(
        "holes",
        "holes = [[[14, 4], [16, 4], [16, 6], [14, 6]]]",
    ));
    says(
        &m,
        &[
            "bad.toml:4:",
            "`workspace.holes[0]`",
            "outside workspace.outer",
            "strictly inside",
        ],
    );
}

#[test]
fn hole_crossing_outer() {
    let t = with(
        "holes",
        "holes = [\n  [[8, 4],\n   [12, 4],\n   [12, 6], [8, 6]],\n]",
    );
    let m = refused(&t);
    // Edge 0 of the hole, [8, 4] to [12, 4], starts on line 5.
    says(
        &m,
        &[
            "bad.toml:5:",
            "`workspace.holes[0]`",
            "edge 0",
            "workspace.outer",
            "strictly inside",
        ],
    );
}

#[test]
fn hole_touching_outer() {
    let m = refused(&with("holes", "holes = [[[10, 5], [8, 4], [8, 6]]]"));
    says(
        &m,
        &[
            "bad.toml:4:",
            "`workspace.holes[0]`",
            "crosses or touches",
            "strictly inside",
        ],
    );
}

#[test]
fn two_overlapping_holes() {
    let t = with(
        "holes",
        "holes = [\n  [[2, 2], [5, 2], [5, 5], [2, 5]],\n  [[4, 4], [7, 4], [7, 7], [4, 7]],\n]",
    );
    let m = refused(&t);
    says(
        &m,
        &[
            "bad.toml:6:",
            "`workspace.holes[1]`",
            "workspace.holes[0]",
            "pairwise disjoint",
            "merge",
        ],
    );
}

#[test]
fn hole_inside_another_hole() {
    let t = with(
        "holes",
        "holes = [[[2, 2], [8, 2], [8, 8], [2, 8]], [[4, 4], [5, 4], [5, 5], [4, 5]]]",
    );
    let m = refused(&t);
    says(
        &m,
        &[
            "bad.toml:4:",
            "`workspace.holes[1]`",
            "lies inside workspace.holes[0]",
            "disjoint",
        ],
    );
    // The same with the big one second.
    let t = with(
        "holes",
        "holes = [[[4, 4], [5, 4], [5, 5], [4, 5]], [[2, 2], [8, 2], [8, 8], [2, 8]]]",
    );
    let m = refused(&t);
    says(
        &m,
        &[
            "`workspace.holes[1]`",
            "workspace.holes[0] lies inside workspace.holes[1]",
        ],
    );
}

#[test]
fn landmark_outside_workspace() {
    let m = refused(&with("x =", "x = 15.0"));
    says(
        &m,
        &[
            "bad.toml:13:",
            "`landmarks[0]`",
            "(15, 5)",
            "outside the workspace (workspace.outer)",
            "5.0000 from the nearest wall",
            "free space or on a wall",
        ],
    );
}

#[test]
fn landmark_inside_obstacle() {
    let t = with("x =", "x = 5.0");
    let m = refused(&t);
    says(
        &m,
        &[
            "bad.toml:13:",
            "`landmarks[0]`",
            "inside obstacle 0 (workspace.holes[0])",
            "1.0000 from the nearest wall",
            "free space or on a wall",
        ],
    );
}

#[test]
fn nan_and_inf_coordinates() {
    let m = refused(&with(
        "outer",
        "outer = [[0, 0], [10, nan], [10, 10], [0, 10]]",
    ));
    says(
        &m,
        &[
            "bad.toml:3:",
            "`workspace.outer`",
            "vertex 1",
            "not a finite",
            "magnitude at most",
        ],
    );
    let m = refused(&with(
        "holes",
        "holes = [[[4, 4], [6, 4], [inf, 6], [4, 6]]]",
    ));
    says(
        &m,
        &[
            "bad.toml:4:",
            "`workspace.holes[0]`",
            "vertex 2",
            "not a finite",
        ],
    );
    let m = refused(&with("x =", "x = nan"));
    says(
        &m,
        &[
            "bad.toml:13:",
            "`landmarks[0]`",
            "not finite",
            "real numbers",
        ],
    );
    let m = refused(&with("y =", "y = -inf"));
    says(&m, &["bad.toml:13:", "`landmarks[0]`", "not finite"]);
    let m = refused(&with(
        "outer",
        "outer = [[0, 0], [1e300, 0], [10, 10], [0, 10]]",
    ));
    says(&m, &["vertex 1", "magnitude at most 1e12"]);
}

#[test]
fn range_not_positive_or_bad_string() {
    for (v, shown) in [
        ("0", "0 is not"),
        ("-2.5", "-2.5 is not"),
        ("nan", "NaN is not"),
        ("-inf", "-inf is not"),
        ("\"far\"", "\"far\" is not"),
        ("true", "a boolean is not"),
    ] {
        let m = refused(&with("range", &format!("range = {v}")));
        says(
            &m,
            &[
                "bad.toml:6:",
                "`sensor.range`",
                shown,
                "number > 0",
                "\"inf\"",
            ],
        );
    }
    // And the valid spellings of infinity.
    for v in ["inf", "\"inf\"", "\"Inf\""] {
        assert_eq!(
            parse(&with("range", &format!("range = {v}")))
                .unwrap()
                .sensors
                .range(),
            None
        );
    }
}

#[test]
fn fov_not_in_0_360() {
    for v in ["0", "-30", "360.5", "nan", "inf"] {
        let m = refused(&with("fov_deg", &format!("fov_deg = {v}")));
        says(&m, &["bad.toml:7:", "`sensor.fov_deg`", "(0, 360]"]);
    }
    assert!(parse(&with("fov_deg", "fov_deg = 360")).is_ok());
}

#[test]
fn min_landmarks_zero_or_above_255() {
    for v in ["0", "256", "-1"] {
        let m = refused(&with("min_landmarks", &format!("min_landmarks = {v}")));
        says(&m, &["bad.toml:8:", "`sensor.min_landmarks`", "1 to 255"]);
    }
}

#[test]
fn theta_step_not_dividing_360() {
    for v in ["7", "0", "-5", "360", "nan"] {
        let m = refused(&with("theta_step_deg", &format!("theta_step_deg = {v}")));
        says(
            &m,
            &[
                "bad.toml:11:",
                "`grid.theta_step_deg`",
                "divide 360",
                "such as 1, 2, 2.5, 5 or 10",
            ],
        );
    }
    let s = parse(&with("theta_step_deg", "theta_step_deg = 2.5")).unwrap();
    assert_eq!(s.grid.layers(), 144);
}

#[test]
fn theta_step_not_below_fov() {
    let t = with("theta_step_deg", "theta_step_deg = 90");
    let m = refused(&t);
    says(
        &m,
        &[
            "bad.toml:11:",
            "`grid.theta_step_deg`",
            "not smaller than the opening 90",
            "below 90",
        ],
    );
}

#[test]
fn resolution_zero_or_huge() {
    for v in ["0", "-4", "100000"] {
        let m = refused(&with("resolution", &format!("resolution = {v}")));
        says(&m, &["bad.toml:10:", "`grid.resolution`", "1 to 16384"]);
    }
}

#[test]
fn both_resolution_and_cell_size() {
    let t = with("resolution", "resolution = 32\ncell_size = 0.5");
    let m = refused(&t);
    says(
        &m,
        &["bad.toml:11:", "`grid.cell_size`", "both", "exactly one"],
    );
}

#[test]
fn neither_resolution_nor_cell_size() {
    let m = refused(&with("resolution", ""));
    says(
        &m,
        &[
            "bad.toml:",
            "`grid`",
            "neither",
            "resolution = 256",
            "cell_size = 0.05",
        ],
    );
}

#[test]
fn cell_size_not_positive() {
    for v in ["0", "-0.5", "nan", "inf"] {
        let m = refused(&with("resolution", &format!("cell_size = {v}")));
        says(&m, &["bad.toml:10:", "`grid.cell_size`", "length > 0"]);
    }
}

#[test]
fn robot_radius_negative() {
    let m = refused(&(BASE.to_string() + "[robot]\nradius = -0.1\n"));
    says(&m, &["bad.toml:16:", "`robot.radius`", "-0.1", ">= 0"]);
}

#[test]
fn pan_limit_out_of_range() {
    for v in ["-1", "200", "nan"] {
        let m =
            refused(&(BASE.to_string() + &format!("[robot]\nradius = 0.1\npan_limit_deg = {v}\n")));
        says(&m, &["bad.toml:17:", "`robot.pan_limit_deg`", "[0, 180]"]);
    }
}

#[test]
fn placement_not_inside_border_both() {
    let m = refused(&(BASE.to_string() + "[optimize]\nplacement = \"anywhere\"\n"));
    says(
        &m,
        &[
            "bad.toml:16:",
            "`optimize.placement`",
            "\"anywhere\"",
            "\"inside\", \"border\" or \"both\"",
        ],
    );
}

#[test]
fn min_distance_not_positive() {
    for v in ["0", "-1", "nan"] {
        let m = refused(&(BASE.to_string() + &format!("[optimize]\nmin_distance = {v}\n")));
        says(
            &m,
            &["bad.toml:16:", "`optimize.min_distance`", "length > 0"],
        );
    }
}

#[test]
fn plan_pose_with_two_numbers() {
    let m =
        refused(&(BASE.to_string() + "[[plan]]\nstart = [1.0, 1.0]\ngoal = [9.0, 1.0, 90.0]\n"));
    says(
        &m,
        &[
            "bad.toml:16:",
            "`plan[0].start`",
            "2 numbers",
            "[x, y, theta_deg]",
        ],
    );
    let m =
        refused(&(BASE.to_string() + "[[plan]]\nstart = [1.0, 1.0, 0]\ngoal = [9.0, nan, 90.0]\n"));
    says(&m, &["bad.toml:17:", "`plan[0].goal`", "not all finite"]);
    let m = refused(
        &(BASE.to_string()
            + "[[plan]]\nstart = [1.0, 1.0, 0]\ngoal = [9.0, 1, 90.0]\nstart_pan_deg = 270\n"),
    );
    says(
        &m,
        &["bad.toml:18:", "`plan[0].start_pan_deg`", "[-180, 180]"],
    );
}

#[test]
fn more_than_255_landmarks_are_accepted() {
    // Counts were stored in a byte and 256 landmarks were refused; real
    // warehouses have 100-300 reflectors (issue 30). BASE has one.
    let mut t = BASE.to_string();
    for k in 0..300 {
        t.push_str(&format!(
            "[[landmarks]]\nx = {}\ny = 1.0\n",
            0.01 * k as f64 + 0.5
        ));
    }
    assert_eq!(parse(&t).unwrap().landmarks.len(), 301);
}

#[test]
fn grid_too_large_for_memory() {
    // 16384^2 cells x 36000 layers: ~10^13 voxels, beyond any machine, so
    // the refusal does not depend on this one's memory or environment.
    let t = with("resolution", "resolution = 16384")
        .replace("theta_step_deg = 10", "theta_step_deg = 0.01");
    match parse(&t) {
        Err(e @ Error::GridTooLarge { .. }) => {
            let Error::GridTooLarge {
                nx,
                ny,
                layers,
                voxels,
                needed_mib,
                ..
            } = &e
            else {
                unreachable!()
            };
            assert_eq!((*nx, *ny, *layers), (16384, 16384, 36000));
            assert_eq!(*voxels, 16384 * 16384 * 36000);
            assert!(*needed_mib > *voxels / (1 << 20), "{needed_mib} MiB");
            says(
                &e.to_string(),
                &[
                    "bad.toml",
                    "16384 x 16384 cells x 36000 layers",
                    &format!("{needed_mib} MiB"),
                    "lower [grid] resolution",
                ],
            );
        }
        other => panic!("expected GridTooLarge, got {other:?}"),
    }
    // A tiny cell size: 10^8 columns, refused before allocation as well.
    let t = with("resolution", "cell_size = 1e-7");
    assert!(matches!(parse(&t), Err(Error::GridTooLarge { .. })));
}

/// An override's refusal names the override (by its [`SceneOverrides`]
/// field), the scene field it replaces and what is valid; never a line of
/// the file, never a command-line flag.
#[test]
fn overrides_are_checked_and_named() {
    let bad = |ov: SceneOverrides| match parse_scene(BASE, ORIGIN, &ov) {
        Err(e @ Error::Parameter { .. }) => {
            let Error::Parameter { name, .. } = &e else {
                unreachable!()
            };
            (*name, e.to_string())
        }
        other => panic!("expected Error::Parameter, got {other:?}"),
    };
    let cases = [
        (
            SceneOverrides {
                fov_deg: Some(0.0),
                ..Default::default()
            },
            "fov_deg",
            &["fov_deg 0: ", "`sensor.fov_deg` of bad.toml", "(0, 360]"][..],
        ),
        (
            SceneOverrides {
                theta_step_deg: Some(7.0),
                ..Default::default()
            },
            "theta_step_deg",
            &["theta_step_deg 7: ", "`grid.theta_step_deg`", "divide 360"],
        ),
        (
            SceneOverrides {
                resolution: Some(0),
                ..Default::default()
            },
            "resolution",
            &["resolution 0: ", "`grid.resolution`", "1 to 16384"],
        ),
        (
            SceneOverrides {
                range: Some(Some(-1.0)),
                ..Default::default()
            },
            "range",
            &["range -1: ", "`sensor.range`", "> 0"],
        ),
        (
            SceneOverrides {
                min_landmarks: Some(0),
                ..Default::default()
            },
            "min_landmarks",
            &["min_landmarks 0: ", "`sensor.min_landmarks`", "1 to 255"],
        ),
        (
            SceneOverrides {
                min_distance: Some(0.0),
                ..Default::default()
            },
            "min_distance",
            &["min_distance 0: ", "`optimize.min_distance`", "> 0"],
        ),
        (
            SceneOverrides {
                cell_size: Some(-1.0),
                ..Default::default()
            },
            "cell_size",
            &["cell_size -1: ", "`grid.cell_size`", "> 0"],
        ),
    ];
    for (ov, want, parts) in cases {
        let (name, m) = bad(ov);
        assert_eq!(name, want, "{m}");
        says(&m, parts);
        says(&m, &["overrides", "bad.toml"]);
        // No flag, and no line of the file: the value did not come from it.
        let line = m
            .split("bad.toml:")
            .skip(1)
            .any(|rest| rest.starts_with(|c: char| c.is_ascii_digit()));
        assert!(!m.contains("--") && !line, "{m}");
    }
    // A valid override replaces the file's value.
    let s = parse_scene(
        BASE,
        ORIGIN,
        &SceneOverrides {
            range: Some(None),
            cell_size: Some(0.5),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(s.sensors.range(), None);
    assert_eq!(s.grid.cells, locspace::scene::CellSpec::CellSize(0.5));
}

#[test]
fn regression_theta_step_below_the_layer_cap_is_not_said_to_not_divide_360() {
    // 0.001 divides 360; 360000 layers are over the cap, which is the reason.
    let m = refused(&with("theta_step_deg", "theta_step_deg = 0.001"));
    says(
        &m,
        &[
            "bad.toml:11:",
            "`grid.theta_step_deg`",
            "too many layers",
            "360000",
            "cap of 65535",
            "smallest step allowed is 360 / 65535",
        ],
    );
    assert!(!m.contains("does not divide"), "{m}");
    let ov = SceneOverrides {
        theta_step_deg: Some(0.001),
        ..Default::default()
    };
    let m = parse_scene(BASE, ORIGIN, &ov).unwrap_err().to_string();
    says(&m, &["theta_step_deg 0.001: ", "too many layers", "65535"]);
    // The cap itself is fine: 360 / 65535 (times a finer opening check).
    assert!(parse(&with("theta_step_deg", "theta_step_deg = 0.01")).is_ok());
}

#[test]
fn regression_cell_size_1e_300_printed_wrapped_cell_counts() {
    // It used to say "18446744073709551615 x 18446744073709551615 cells".
    let m = refused(&with("resolution", "cell_size = 1e-300"));
    says(
        &m,
        &[
            "bad.toml:10:",
            "`grid.cell_size`",
            "about 10^301 x 10^301 cells",
            "about 10^603 voxels",
            "at least 0.00001",
        ],
    );
    assert!(!m.contains("18446744073709551615"), "{m}");
    let ov = SceneOverrides {
        cell_size: Some(1e-300),
        ..Default::default()
    };
    let m = parse_scene(BASE, ORIGIN, &ov).unwrap_err().to_string();
    says(&m, &["cell_size 1e-300: ", "`grid.cell_size`", "10^301"]);
    // The smallest positive float too (whose ratios overflow to infinity).
    let m = refused(&with("resolution", "cell_size = 5e-324"));
    says(&m, &["`grid.cell_size`", "about 10^324 x 10^324 cells"]);
    assert!(!m.contains("inf"), "{m}");
}

#[test]
fn regression_huge_inputs_were_echoed_as_300_digit_numbers() {
    for (key, line, field) in [
        ("fov_deg", "fov_deg = 1e300", "`sensor.fov_deg`"),
        ("range", "range = -1e300", "`sensor.range`"),
        ("resolution", "cell_size = -1e300", "`grid.cell_size`"),
        ("x =", "x = 1e300", "`landmarks[0]`"),
    ] {
        let m = refused(&with(key, line));
        says(&m, &[field, "1e300"]);
        assert!(!m.contains("00000000000"), "{m}");
    }
    let m = refused(
        &(BASE.to_string()
            + "[robot]
radius = -1e300
"),
    );
    says(&m, &["`robot.radius`", "-1e300 is not valid"]);
}

#[test]
fn regression_radius_override_was_blamed_on_the_files_robot_radius() {
    let s = parse(BASE).unwrap();
    let e = s.with_robot(Some(1e9), None).unwrap_err();
    assert!(
        matches!(e, Error::Parameter { name: "radius", .. }),
        "{e:?}"
    );
    says(
        &e.to_string(),
        &[
            "radius 1000000000: ",
            "overrides `robot.radius` of bad.toml",
            "does not fit",
            "10 x 10",
            "below 5",
        ],
    );
    let e = s.with_robot(Some(-1.0), None).unwrap_err().to_string();
    says(&e, &["radius -1: ", "`robot.radius`", ">= 0"]);
    let e = s.with_robot(None, Some(200.0)).unwrap_err().to_string();
    says(
        &e,
        &["pan_limit_deg 200: ", "`robot.pan_limit_deg`", "[0, 180]"],
    );
    let ok = s.with_robot(Some(0.25), Some(30.0)).unwrap();
    let r = ok.robot.unwrap();
    assert_eq!((r.radius, r.pan_limit), (0.25, 30f64.to_radians()));
    // The file's pan limit is kept exactly when only the radius is given.
    let f = parse(
        &(BASE.to_string()
            + "[robot]
radius = 0.1
pan_limit_deg = 33.3
"),
    )
    .unwrap();
    let g = f.with_robot(Some(0.2), None).unwrap();
    assert_eq!(g.robot.unwrap().pan_limit, f.robot.unwrap().pan_limit);
    assert!(matches!(
        locspace::scene::Robot::new(0.1, f64::NAN),
        Err(Error::Parameter {
            name: "pan_limit_deg",
            ..
        })
    ));
}

#[test]
fn unreadable_file_names_the_path() {
    let e = Scene::load(
        std::path::Path::new("/nonexistent/dir/x.toml"),
        &SceneOverrides::default(),
    )
    .unwrap_err()
    .to_string();
    says(&e, &["/nonexistent/dir/x.toml", "cannot read scene file"]);
}

fn room() -> Workspace {
    parse(BASE).unwrap().workspace
}

#[test]
fn landmark_a_hair_outside_a_wall_is_snapped_into_w() {
    // Snap tolerance: 1e-7 of the extent 10, i.e. 1e-6.
    let s = parse(&with("x =", "x = -1e-9")).unwrap();
    let p = s.landmarks[0].pos;
    assert!(room().contains(p), "{p:?} not in W");
    assert!(p.x.abs() <= 1e-12 && p.y == 5.0, "{p:?}");
    // Near a corner it lands on the corner itself.
    let t = with("x =", "x = 10.0000000005").replace("y = 5.0", "y = -3e-10");
    let s = parse(&t).unwrap();
    assert_eq!(s.landmarks[0].pos, DVec2::new(10.0, 0.0));
    // Just outside an obstacle's wall, into the hole: onto the wall.
    let s = parse(&with("x =", "x = 4.0000000001")).unwrap();
    let p = s.landmarks[0].pos;
    assert!(room().contains(p) && (p.x - 4.0).abs() < 1e-9, "{p:?}");
    // A point of W near a wall stays put (the engine treats it as on the wall).
    let s = parse(&with("x =", "x = 1e-9")).unwrap();
    assert_eq!(s.landmarks[0].pos, DVec2::new(1e-9, 5.0));
}

#[test]
fn landmark_a_millimetre_outside_a_wall_is_refused() {
    let m = refused(&with("x =", "x = -1e-3"));
    says(
        &m,
        &[
            "bad.toml:13:",
            "`landmarks[0]`",
            "outside the workspace (workspace.outer)",
            "0.0010 from the nearest wall",
            "[0, 10] to [0, 0]",
            "within 1.0e-6 of a wall are moved onto it",
        ],
    );
}

#[test]
fn with_landmarks_validates_like_the_file() {
    let s = parse(BASE).unwrap();
    let e = s
        .with_landmarks(&[DVec2::new(1.0, 1.0), DVec2::new(5.0, 5.0)])
        .unwrap_err()
        .to_string();
    says(&e, &["bad.toml", "`landmarks[1]`", "inside obstacle"]);
    let ok = s.with_landmarks(&[DVec2::new(10.0 + 1e-9, 3.0)]).unwrap();
    assert!(ok.workspace.contains(ok.landmarks[0].pos));
    assert_eq!(
        s.with_landmarks(&vec![DVec2::new(1.0, 1.0); 300])
            .unwrap()
            .landmarks
            .len(),
        300
    );
    let many = vec![DVec2::new(1.0, 1.0); locspace::scene::MAX_LANDMARKS + 1];
    says(
        &s.with_landmarks(&many).unwrap_err().to_string(),
        &["65536 landmarks", "at most 65535"],
    );
}

#[test]
fn regression_vertex_with_three_numbers_is_not_truncated() {
    // Read as [f64; 2], [10, 0, 3] used to pass as [10, 0] silently.
    let m = refused(&with(
        "holes",
        "holes = [[[4, 4], [6, 4, 1], [6, 6], [4, 6]]]",
    ));
    says(&m, &["`workspace.holes[0]`", "vertex 1", "3 numbers"]);
}

#[test]
fn regression_name_with_control_characters_round_trips() {
    // Rust's Debug escapes (\u{7f}) are not TOML; to_toml must write TOML.
    let s = parse(&with("name", "name = \"a\\u007Fb \\\"q\\\" é\"")).unwrap();
    let back = parse_scene(&s.to_toml(), ORIGIN, &SceneOverrides::default()).unwrap();
    assert_eq!(back.name, "a\u{7f}b \"q\" é");
}

#[test]
fn cli_exits_with_code_2_and_the_message() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.toml");
    std::fs::write(&path, with("fov_deg", "fov = 90")).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_locspace-gpu"))
        .args(["build", path.to_str().unwrap(), "--backend", "cpu", "--out"])
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    says(&err, &["bad.toml:7:", "`sensor.fov`", "unknown field"]);
}

#[test]
fn regression_cli_override_refusal_exits_with_code_2() {
    // An override refused as Error::Parameter is bad input like the file's.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ok.toml");
    std::fs::write(&path, BASE).unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_locspace-gpu"))
        .args(["build", path.to_str().unwrap(), "--backend", "cpu"])
        .args(["--resolution", "0", "--out"])
        .arg(dir.path().join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{out:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    says(&err, &["resolution 0", "`grid.resolution`", "1 to 16384"]);
}

/// Every file in tests/regressions/ (inputs that once went wrong) is
/// refused with the message its `# expect:` lines give ("bad.toml" standing
/// for the file's path), or, marked `# accept`, read and written back.
#[test]
fn regression_files_behave_as_recorded() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/regressions");
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        n += 1;
        let text = std::fs::read_to_string(&path).unwrap();
        let origin = path.display().to_string();
        let expects: Vec<String> = text
            .lines()
            .filter_map(|l| l.strip_prefix("# expect: "))
            .map(|e| e.replace("bad.toml", &origin))
            .collect();
        let accept = text.lines().any(|l| l.trim() == "# accept");
        assert!(
            accept == expects.is_empty(),
            "{origin}: give `# accept` or `# expect:` lines"
        );
        match Scene::load(&path, &SceneOverrides::default()) {
            Ok(s) => {
                assert!(accept, "{origin}: accepted, expected {expects:?}");
                let back = parse_scene(&s.to_toml(), &origin, &SceneOverrides::default())
                    .unwrap_or_else(|e| panic!("{origin}: written scene does not read back: {e}"));
                assert_eq!(back, s, "{origin}");
            }
            Err(e) => {
                assert!(!accept, "{origin}: refused: {e}");
                says(
                    &e.to_string(),
                    &expects.iter().map(|s| s.as_str()).collect::<Vec<_>>(),
                );
            }
        }
    }
    assert!(n >= 5, "only {n} regression files");
}

#[test]
fn roi_mask_without_a_map_is_refused() {
    let text = format!("{BASE}[[roi]]\nmask = \"dock.png\"\n");
    let m = refused(&text);
    says(
        &m,
        &["bad.toml:16", "roi[0].mask", "map-based scene", "polygon"],
    );
}

#[test]
fn roi_with_both_or_neither_shape_is_refused() {
    let both = format!("{BASE}[[roi]]\npolygon = [[0, 0], [1, 0], [1, 1]]\nmask = \"dock.png\"\n");
    says(&refused(&both), &["roi[0].mask", "both polygon and mask"]);
    let neither = format!("{BASE}[[roi]]\nname = \"dock\"\n");
    says(
        &refused(&neither),
        &["roi[0]", "neither polygon nor mask", "mask = "],
    );
}
