//! `section-service beamdyn-read FILE [--compact]`: read an OpenFAST BeamDyn blade file and print its
//! stations' stiffness and mass matrices in our frame and order as JSON (docs/cli.md, docs/formats.md).
use super::CliError;
use section_service::files::parse_beamdyn_blade;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// The BeamDyn blade input file (`*_BeamDyn_blade.dat`).
    pub file: PathBuf,
    /// One line of JSON instead of indented JSON.
    #[arg(long)]
    pub compact: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let text = std::fs::read_to_string(&args.file)
        .map_err(|e| format!("{}: cannot read: {e}", args.file.display()))?;
    let blade = parse_beamdyn_blade(&text)
        .map_err(|e| e.into_section_error(&args.file.display().to_string()))?;
    super::print_json(&blade, args.compact)
}
