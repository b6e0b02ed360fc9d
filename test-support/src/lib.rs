//! Helpers shared by the tests of every crate of the workspace.
//!
//! - [`run`] and the command-line contract checks ([`assert_argument_errors`], [`assert_help_and_version`],
//!   [`one_line_failure`], [`one_line_error`]): a binary as a process, its exit code and its two streams;
//! - [`run_with_closed_stdout`]: a binary whose stdout reader goes away early (`| head -c 10`);
//! - [`temp_dir`]: a fresh directory removed when the handle is dropped; [`sorted_names`]: a folder's listing;
//! - [`binary`] and [`Service`]: the workspace's real binaries, a `section-service serve` process on a free
//!   loopback port, killed on drop;
//! - [`Nginx`]: a real nginx with the shipped `deploy/nginx/` configuration in front of service replicas;
//! - [`rel`], [`max_rel_diff`], [`assert_sig`], [`series_rel_diff`]: the numeric comparisons the tests state
//!   their tolerances with;
//! - [`rectangle_json`], [`steel`], [`non_positive_definite_ply`]: the meshes and materials several tests
//!   build;
//! - [`mutate_json`], [`cut_at_seed`]: damaged copies of a valid document for the parsers' property tests;
//! - [`outer_strip_scene`], [`write_outer_strip_scene`]: a coupled scene that the engine's and the
//!   end-to-end tests both run; [`SUMMARY_FIELDS`]: what every `summary.json` holds.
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

pub use dirs::{scratch_path, sorted_names, temp_dir};
pub use mesh::{non_positive_definite_ply, rectangle_json, steel, E_STEEL, NU_STEEL, RHO_STEEL};
pub use mutate::{cut_at_seed, mutate_json, property_cases, Mutation, MUTATION_KINDS};
pub use nginx::{nginx_binary, Nginx};
pub use numeric::{assert_sig, max_rel_diff, read_numeric_csv, rel, series_rel_diff};
pub use pipes::run_with_closed_stdout;
pub use process::{
    assert_argument_errors, assert_help_and_version, assert_success, one_line_error,
    one_line_failure, run, CliCase,
};
pub use scenes::{outer_strip_scene, write_outer_strip_scene, SUMMARY_FIELDS};
pub use service::{binary, Service};
pub use tempfile::TempDir;
