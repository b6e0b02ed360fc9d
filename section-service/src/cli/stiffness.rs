//! `section-service stiffness`.
use super::CliError;

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<(), CliError> {
    Err("'stiffness' is not implemented yet".into())
}
