//! The `navrl` binary: parse the command line, run the library, report errors.

use clap::Parser;

fn main() {
    let cli = navrl::cli::Cli::parse();
    if let Err(err) = navrl::cli::run(cli) {
        eprintln!("error: {err:#}");
        std::process::exit(2);
    }
}
