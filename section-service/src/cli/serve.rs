//! `section-service serve`.
use super::CliError;

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<(), CliError> {
    Err("'serve' is not implemented yet".into())
}
