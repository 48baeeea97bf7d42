//! The `whorl` binary: parses the command line and calls the library.

use clap::Parser;

fn main() -> std::process::ExitCode {
    let cli = whorl::cli::Cli::parse();
    match whorl::cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("whorl: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
