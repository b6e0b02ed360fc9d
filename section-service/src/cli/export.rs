//! `section-service export MESH --format vabs [--out FILE]`: write a mesh (any input `analyze` reads) as
//! a VABS input (docs/formats.md). Reading the output back gives an equal mesh.
use super::analyze::{load_mesh, InputFormat};
use super::CliError;
use section_service::files::write_vabs;
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Mesh file (Mesh JSON, `.msh`, VABS input or a BECAS folder, as for `analyze`).
    pub mesh: PathBuf,
    /// Output format (only `vabs` in this version).
    #[arg(long, value_enum)]
    pub format: OutputFormat,
    /// Input format; by default from the extension, as for `analyze`.
    #[arg(long = "input-format", value_enum)]
    pub input_format: Option<InputFormat>,
    /// Materials by name for `.msh` input (as for `analyze`).
    #[arg(long)]
    pub materials: Option<PathBuf>,
    /// Physical group to material for `.msh` input (as for `analyze`; repeatable).
    #[arg(long = "material-map", value_name = "GROUP=MATERIAL")]
    pub material_map: Vec<String>,
    /// Write here instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OutputFormat {
    Vabs,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let mesh = load_mesh(
        &args.mesh,
        args.input_format,
        args.materials.as_deref(),
        &args.material_map,
    )?;
    let text = match args.format {
        OutputFormat::Vabs => {
            write_vabs(&mesh).map_err(|e| format!("{}: {e}", args.mesh.display()))?
        }
    };
    match &args.out {
        Some(path) => std::fs::write(path, text)
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))?,
        None => shared::cli_output::print_stdout(&text)?,
    }
    Ok(())
}
