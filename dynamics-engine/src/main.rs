//! `dynamics-engine`: see `dynamics_engine::cli` for the commands and exit codes.
use dynamics_engine::cli::{parse_args, Parsed};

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
    if let Err(e) = dynamics_engine::cli::execute(cli) {
        // One line, whatever the message contains (architecture.md §4: exit 2 with one clear line).
        let line = e.to_string().replace(['\n', '\r'], " ");
        eprintln!("error: {line}");
        std::process::exit(e.exit_code());
    }
}
