//! Command line (docs/cli.md):
//!
//! - `dynamics-engine run SCENE.json --out DIR [--service URL] [--service-*] [--cache-dir DIR]`: run a scene and
//!   write `DIR/timeseries.csv`, `DIR/summary.json`, `DIR/figures/*.png`.
//! - `dynamics-engine check SCENE.json`: parse and validate only.
//! - `dynamics-engine bench [--out FILE] [--quick]`: the four-bar time-against-error table.
//!
//! Exit codes: 0 success; 2 bad input (one line on stderr naming the field); 1 a run that started
//! but failed (Newton divergence, step collapse, I/O), also one line. Command-line argument errors
//! are bad input too (exit 2, one line: clap's message and its tip, without the usage block);
//! `--help` and `--version` print and exit 0. [`CliError`] maps the library's errors to these codes.
use clap::error::ErrorKind;
use clap::{Parser, Subcommand};
use dynamics_engine::run::{run_to_dir, RunError, RunOptions};
use dynamics_engine::scene::{SceneError, ValidScene};
use dynamics_engine::section_source::http_client::ServiceLimits;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Parser, Debug)]
#[command(
    name = "dynamics-engine",
    version,
    about = "vamflex flexible multibody dynamics"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run a scene and write timeseries.csv, summary.json and figures/ into DIR.
    Run {
        scene: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Section service base URL (only needed by mesh / section_id sections).
        #[arg(long)]
        service: Option<String>,
        #[command(flatten)]
        limits: ServiceArgs,
        /// Local cache of section analyses when no service is given.
        #[arg(long, default_value = ".vamflex-cache")]
        cache_dir: PathBuf,
        /// Do not draw figures (faster for sweeps).
        #[arg(long)]
        no_figures: bool,
    },
    /// Parse and validate a scene; print a one-line summary.
    Check { scene: PathBuf },
    /// Four-bar benchmark: wall time, steps, Newton iterations and peak-z_C error against tolerance
    /// and fixed step size. Writes a Markdown table.
    Bench {
        /// The four-bar scene to benchmark.
        #[arg(long, default_value = "scenes/four-bar.json")]
        scene: PathBuf,
        /// Markdown output file (default: print to stdout).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Fewer, cheaper rows (for a smoke test).
        #[arg(long)]
        quick: bool,
    },
}

/// How long to wait for the section service (docs/cli.md, "Waiting for the service").
#[derive(clap::Args, Debug, Clone)]
pub struct ServiceArgs {
    /// Seconds one attempt may take, from connecting to the end of the answer.
    #[arg(long, value_name = "SECONDS", default_value = "120", value_parser = parse_seconds)]
    pub service_timeout: Duration,
    /// Seconds to establish the connection of one attempt.
    #[arg(long, value_name = "SECONDS", default_value = "5", value_parser = parse_seconds)]
    pub service_connect_timeout: Duration,
    /// Seconds one query may take, all its attempts and waits included.
    #[arg(long, value_name = "SECONDS", default_value = "300", value_parser = parse_seconds)]
    pub service_deadline: Duration,
    /// Attempts per query (the first try included).
    #[arg(long, value_name = "N", default_value = "6",
          value_parser = clap::value_parser!(u32).range(1..=100))]
    pub service_attempts: u32,
}

impl ServiceArgs {
    pub fn limits(&self) -> ServiceLimits {
        ServiceLimits {
            connect_timeout: self.service_connect_timeout,
            request_timeout: self.service_timeout,
            deadline: self.service_deadline,
            attempts: self.service_attempts,
        }
    }
}

/// A positive number of seconds, at most a day (fractions allowed: `0.5`).
fn parse_seconds(s: &str) -> Result<Duration, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v <= 86_400.0 => Ok(Duration::from_secs_f64(v)),
        Ok(_) => Err(format!("'{s}' is not a number of seconds in (0, 86400]")),
        Err(_) => Err(format!("'{s}' is not a number of seconds")),
    }
}

/// One line for a clap error (`shared::cli_error`), naming this program's subcommands.
pub fn clap_error_line(e: &clap::Error) -> String {
    shared::cli_error::clap_error_line(e, "run, check, bench")
}

/// What to do with a command line: run it, or exit now with a code after printing `text`
/// (help/version on stdout with 0; an argument error as one line on stderr with 2).
#[derive(Debug)]
pub enum Parsed {
    Run(Cli),
    Exit { code: i32, text: String },
}

/// Parse `args` (program name first) without exiting (module doc: exit codes).
pub fn parse_args<I, T>(args: I) -> Parsed
where
    I: IntoIterator<Item = T>,
    T: Into<std::ffi::OsString> + Clone,
{
    match Cli::try_parse_from(args) {
        Ok(c) => Parsed::Run(c),
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => {
            Parsed::Exit {
                code: 0,
                text: e.to_string(),
            }
        }
        Err(e) => Parsed::Exit {
            code: 2,
            text: clap_error_line(&e),
        },
    }
}

/// A CLI failure: bad input exits 2, a run that failed exits 1. Both print one line.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// The scene file is unreadable or not a valid scene.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The run rejected its input or failed ([`RunError::is_bad_input`]).
    #[error(transparent)]
    Run(#[from] RunError),
    /// An output file of the command could not be written.
    #[error("{}: {source}", .path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Standard output could not be written (a closed pipe is not an error: docs/cli.md).
    #[error("writing to standard output: {0}")]
    Stdout(std::io::Error),
}

impl CliError {
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Scene(_) => 2,
            CliError::Run(e) if e.is_bad_input() => 2,
            CliError::Run(_) | CliError::Write { .. } | CliError::Stdout(_) => 1,
        }
    }
}

/// Parse and validate a scene file.
pub fn load_scene(path: &std::path::Path) -> Result<ValidScene, CliError> {
    Ok(ValidScene::from_file(path)?)
}

/// `dynamics-engine run`: run the scene and write its outputs into `out`.
pub fn run(
    scene: &std::path::Path,
    out: &std::path::Path,
    service: Option<String>,
    service_limits: ServiceLimits,
    cache_dir: PathBuf,
    no_figures: bool,
) -> Result<(), CliError> {
    let sc = load_scene(scene)?;
    let opts = RunOptions {
        service,
        service_limits,
        cache_dir: Some(cache_dir),
        figures: !no_figures,
        progress: true,
        on_step: None,
    };
    let summary = run_to_dir(&sc, out, &opts)?;
    shared::cli_output::eprint_line(&format!(
        "dynamics-engine: {} steps, {} Newton iterations, {:.3} s wall; wrote {}",
        summary.steps,
        summary.newton_iterations,
        summary.wall_time_s,
        out.display()
    ));
    Ok(())
}

/// `dynamics-engine check`: parse and validate the scene, print a one-line summary.
pub fn check(scene: &std::path::Path) -> Result<(), CliError> {
    let sc = load_scene(scene)?;
    shared::cli_output::print_stdout(&format!(
        "ok: {} bodies, {} joints, {} loads, {} sensor columns\n",
        sc.bodies.len(),
        sc.joints.len(),
        sc.loads.len(),
        sc.columns().len()
    ))
    .map_err(CliError::Stdout)
}
