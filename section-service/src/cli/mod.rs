//! One module per subcommand; each exposes `Args` (clap) and `run(Args) -> Result<(), CliError>`.
pub mod analyze;
pub mod bench;
pub mod mesh;
pub mod serve;
pub mod stiffness;

/// A CLI failure: printed as one line, exit code 2.
pub type CliError = Box<dyn std::error::Error + Send + Sync>;
