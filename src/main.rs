//! The `whorl` binary: parses the command line and calls the library. The command line
//! (`cli`) is private to the binary: clap types are not library API.

use clap::Parser;

mod cli;

fn main() -> std::process::ExitCode {
    let cli = cli::Cli::parse();
    match cli::run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("whorl: error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}
