//! `section-service bench`.
use super::CliError;

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<(), CliError> {
    Err("'bench' is not implemented yet".into())
}
