//! `section-service`: the CLI and HTTP front end of the vamflex section library.
//! Bad input exits with code 2 and one line on stderr; so do command-line argument errors (clap's
//! message and tip without the usage block). `--help` and `--version` print and exit 0. A closed stdout
//! (`| head`) ends the program quietly with code 0 (`shared::cli_output`).
use clap::error::ErrorKind;
use clap::{Parser, Subcommand};
use shared::cli_output::{eprint_line, print_stdout};

mod cli;

#[derive(Parser)]
#[command(
    name = "section-service",
    version,
    about = "vamflex cross-section analysis: CLI and HTTP service"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Analyse a mesh (JSON, Gmsh .msh, VABS input or BECAS folder) and print its properties.
    Analyze(cli::analyze::Args),
    /// Write a mesh as a VABS input file.
    Export(cli::export::Args),
    /// Write a generated mesh (rectangle, box, tube) as JSON.
    Mesh(cli::mesh::Args),
    /// Evaluate a sectional law (forces, tangent, secant) at strain states.
    Stiffness(cli::stiffness::Args),
    /// Time against error of the linear analysis.
    Bench(cli::bench::Args),
    /// Mesh and analyse a windIO blade at span stations (BeamDyn files, blade.csv, figures).
    Blade(cli::blade::Args),
    /// Read a BeamDyn blade file and print its stations' matrices in our frame as JSON.
    #[command(name = "beamdyn-read")]
    BeamdynRead(cli::beamdyn::Args),
    /// Run the HTTP service.
    #[cfg(feature = "server")]
    Serve(cli::serve::Args),
}

/// The subcommands, for the "no subcommand given" message.
#[cfg(feature = "server")]
const SUBCOMMANDS: &str = "analyze, export, mesh, stiffness, bench, blade, beamdyn-read, serve";
#[cfg(not(feature = "server"))]
const SUBCOMMANDS: &str = "analyze, export, mesh, stiffness, bench, blade, beamdyn-read";

fn main() {
    // Parallelism lives at the level of sections and strain batches (rayon) and of requests (tokio);
    // faer's own threads inside one factorization only add scheduling overhead at these sizes on
    // few cores (seed mesh, 2 cores: 8-17 ms with them, 6-9 ms without; BENCHMARKS.md).
    faer::set_global_parallelism(faer::Par::Seq);
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) if matches!(e.kind(), ErrorKind::DisplayHelp | ErrorKind::DisplayVersion) => {
            if let Err(err) = print_stdout(&e.to_string()) {
                eprint_line(&format!(
                    "section-service: writing to standard output: {err}"
                ));
                std::process::exit(2);
            }
            return;
        }
        Err(e) => {
            eprint_line(&format!(
                "section-service: {}",
                shared::cli_error::clap_error_line(&e, SUBCOMMANDS)
            ));
            std::process::exit(2);
        }
    };
    let result = match cli.command {
        Command::Analyze(a) => cli::analyze::run(a),
        Command::Export(a) => cli::export::run(a),
        Command::Mesh(a) => cli::mesh::run(a),
        Command::Stiffness(a) => cli::stiffness::run(a),
        Command::Bench(a) => cli::bench::run(a),
        Command::Blade(a) => cli::blade::run(a),
        Command::BeamdynRead(a) => cli::beamdyn::run(a),
        #[cfg(feature = "server")]
        Command::Serve(a) => cli::serve::run(a),
    };
    if let Err(e) = result {
        // No 300-digit numbers in the line (serde prints a float where an integer belongs in full).
        eprint_line(&shared::error::shorten_numbers(&format!(
            "section-service: {e}"
        )));
        std::process::exit(2);
    }
}
