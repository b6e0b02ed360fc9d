//! The command-line error contract shared by both programs (docs/cli.md): a bad command line exits
//! with code 2 and one clear line on stderr. clap's own messages span several lines (the message, tips, a
//! usage block and a "--help" hint); this folds one into a single line. Behind the `cli` feature so that
//! library users of the wire types do not pull in clap.
use clap::error::ErrorKind;

/// One line for a clap error: the message (continuation lines, e.g. the list of missing arguments,
/// joined) plus any `tip:` lines in parentheses, without the usage block. `subcommands` names the
/// program's subcommands for the "no subcommand given" case, e.g. `"run, check, bench"`.
pub fn clap_error_line(e: &clap::Error, subcommands: &str) -> String {
    if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
        return format!("error: a subcommand is required ({subcommands}; see --help)");
    }
    let text = e.to_string();
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        .collect();
    let (tips, msg): (Vec<&str>, Vec<&str>) =
        lines.into_iter().partition(|l| l.starts_with("tip:"));
    let mut line = if msg.is_empty() {
        "error: invalid arguments".to_string()
    } else {
        msg.join(" ")
    };
    if !tips.is_empty() {
        line = format!("{line} ({})", tips.join("; "));
    }
    line
}
