//! One module per subcommand; each exposes `Args` (clap) and `run(Args) -> Result<(), CliError>`.
pub mod analyze;
pub mod beamdyn;
pub mod bench;
pub mod blade;
pub mod export;
pub mod mesh;
#[cfg(feature = "server")]
pub mod serve;
pub mod stiffness;

/// A CLI failure: printed as one line, exit code 2.
pub type CliError = Box<dyn std::error::Error + Send + Sync>;

/// Print `value` as JSON on stdout: one line when `compact`, else indented. A closed pipe ends the
/// program quietly (`shared::cli_output`).
pub fn print_json<T: serde::Serialize>(value: &T, compact: bool) -> Result<(), CliError> {
    let text = if compact {
        serde_json::to_string(value)?
    } else {
        serde_json::to_string_pretty(value)?
    };
    shared::cli_output::print_stdout(&(text + "\n"))?;
    Ok(())
}
