//! `dynamics-engine run SCENE.json --out DIR [--service URL]`. Bad scenes exit 2 with one line.
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "dynamics-engine",
    version,
    about = "vamflex flexible multibody dynamics"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene and write timeseries.csv, summary.json and figures/ into DIR.
    Run {
        scene: std::path::PathBuf,
        #[arg(long)]
        out: std::path::PathBuf,
        #[arg(long)]
        service: Option<String>,
    },
}

fn main() {
    let cli = Cli::parse();
    match cli.command {
        Command::Run { .. } => {
            eprintln!("dynamics-engine: 'run' is not implemented yet");
            std::process::exit(2);
        }
    }
}
