//! `section-service mesh`.
use super::CliError;

#[derive(clap::Args)]
pub struct Args {}

pub fn run(_args: Args) -> Result<(), CliError> {
    Err("'mesh' is not implemented yet".into())
}
