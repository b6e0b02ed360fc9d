//! `section-service analyze`.
use super::CliError;

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<(), CliError> {
    Err("'analyze' is not implemented yet".into())
}
