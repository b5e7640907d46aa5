//! The integration tests: one binary (Cargo `autotests = false`), a module per
//! area, so a change relinks one test executable instead of dozens. `common`
//! is the shared support, compiled once.

mod common;

mod analytic;
mod bound;
mod checkpoint;
mod cli_build;
mod cones;
mod conservative;
mod device_fitness;
mod docs;
mod dxf;
mod evaluate;
mod existing;
mod exports;
mod flags;
mod fuzz_scene;
mod generation;
mod gpu;
mod gpu_components;
mod gpu_fitness;
mod graph;
mod hardening;
mod hardening_answers;
mod hardening_flags;
mod hardening_inputs;
mod hardening_interrupt;
mod hardening_sweep;
mod html_report;
mod landmarks_file;
mod layering;
mod live;
mod many_landmarks;
mod map;
mod map_cli;
mod markers;
mod nav2;
mod objectives;
mod offsets;
mod optimize;
mod output_folder;
mod pictures;
mod placement;
mod planner;
mod robot;
mod roi_mask;
mod route;
mod scene_errors;
mod scene_roundtrip;
mod sensors;
mod serve;
#[cfg(unix)]
mod serve_page;
mod shaders;
mod simplify;
mod spacing;
mod target;
mod tidy;
mod walls;
mod zones;
