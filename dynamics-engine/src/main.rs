//! `dynamics-engine`: a thin binary over the library. [`cli`] has the commands and exit codes, [`bench`]
//! the four-bar benchmark.
mod bench;
mod cli;

use cli::{parse_args, CliError, Command, Parsed};

fn main() {
    let cli = match parse_args(std::env::args_os()) {
        Parsed::Run(c) => c,
        Parsed::Exit { code: 0, text } => {
            print!("{text}");
            return;
        }
        Parsed::Exit { code, text } => {
            eprintln!("{text}");
            std::process::exit(code);
        }
    };
    if let Err(e) = execute(cli.command) {
        // One line, whatever the message contains (docs/cli.md: exit 2 with one clear line).
        let line = e.to_string().replace(['\n', '\r'], " ");
        eprintln!("error: {line}");
        std::process::exit(e.exit_code());
    }
}

/// Execute a parsed command.
fn execute(command: Command) -> Result<(), CliError> {
    match command {
        Command::Run {
            scene,
            out,
            service,
            cache_dir,
            no_figures,
        } => cli::run(&scene, &out, service, cache_dir, no_figures),
        Command::Check { scene } => cli::check(&scene),
        Command::Bench { scene, out, quick } => bench::run(&scene, out.as_deref(), quick),
    }
}
