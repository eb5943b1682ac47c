//! `navrl completions`: a shell completion script, from clap's description of the command line.

use clap::{Args, CommandFactory};
use clap_complete::Shell;

use super::Cli;

/// Arguments of `navrl completions`.
#[derive(Debug, Args)]
pub struct CompletionsArgs {
    /// The shell (bash, zsh, fish, elvish or powershell).
    #[arg(value_enum)]
    pub shell: Shell,
}

/// Runs `navrl completions`: writes the script to stdout.
pub fn run(args: CompletionsArgs) -> anyhow::Result<()> {
    let mut command = Cli::command();
    clap_complete::generate(args.shell, &mut command, "navrl", &mut std::io::stdout());
    Ok(())
}
