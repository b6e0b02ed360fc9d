//! `dynamics-engine`: see `dynamics_engine::cli` for the commands and exit codes.
use clap::Parser;

fn main() {
    let cli = dynamics_engine::cli::Cli::parse();
    if let Err(e) = dynamics_engine::cli::execute(cli) {
        // One line, whatever the message contains (architecture.md §4: exit 2 with one clear line).
        let line = e.to_string().replace(['\n', '\r'], " ");
        eprintln!("error: {line}");
        std::process::exit(e.exit_code());
    }
}
