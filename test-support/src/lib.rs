//! Helpers shared by the tests of every crate of the workspace.
//!
//! - [`run`] and the command-line contract checks ([`assert_argument_errors`], [`assert_help_and_version`],
//!   [`one_line_failure`]): a binary as a process, its exit code and its two streams;
//! - [`run_with_closed_stdout`]: a binary whose stdout reader goes away early (`| head -c 10`);
//! - [`temp_dir`]: a fresh directory removed when the handle is dropped;
//! - [`binary`] and [`Service`]: the workspace's real binaries, a `section-service serve` process on a free
//!   loopback port, killed on drop;
//! - [`Nginx`]: a real nginx with the shipped `deploy/nginx/` configuration in front of service replicas;
//! - [`rel`], [`max_rel_diff`], [`assert_sig`], [`series_rel_diff`]: the numeric comparisons the tests state
//!   their tolerances with;
//! - [`rectangle_json`], [`steel`]: the meshes several tests send as JSON;
//! - [`mutate_json`]: damaged copies of a valid JSON document for the parsers' property tests;
//! - [`outer_strip_scene`]: a coupled scene that the engine's and the end-to-end tests both run.
//!
//! Nothing here knows the numerics of the crates under test: it depends on `shared` (the wire types) only.
mod dirs;
mod mesh;
mod mutate;
mod nginx;
mod numeric;
mod pipes;
mod process;
mod scenes;
mod service;

pub use dirs::{scratch_path, temp_dir};
pub use mesh::{rectangle_json, steel, E_STEEL, NU_STEEL, RHO_STEEL};
pub use mutate::{mutate_json, property_cases, Mutation, MUTATION_KINDS};
pub use nginx::{nginx_binary, Nginx};
pub use numeric::{assert_sig, max_rel_diff, read_numeric_csv, rel, series_rel_diff};
pub use pipes::run_with_closed_stdout;
pub use process::{
    assert_argument_errors, assert_help_and_version, assert_success, one_line_failure, run, CliCase,
};
pub use scenes::outer_strip_scene;
pub use service::{binary, Service};
pub use tempfile::TempDir;
