//! `navrl show`: a config with every default written out, or a world's file,
//! as a starting point for a user's own.

use clap::{Args, ValueEnum};

use crate::config::Config;
use crate::shipped::{self, Kind};
use crate::sim::World;

/// What to show.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Showing {
    /// An agent config, resolved: every default written out.
    Config,
    /// A world file, as written (checked to load).
    World,
}

/// Arguments of `navrl show`.
#[derive(Debug, Args)]
pub struct ShowArgs {
    /// `config` or `world`.
    #[arg(value_enum)]
    pub what: Showing,
    /// Its name (`navrl list`) or a path.
    #[arg(value_name = "NAME_OR_FILE")]
    pub name: String,
}

/// Runs `navrl show`.
pub fn run(args: ShowArgs) -> anyhow::Result<()> {
    print!("{}", text(args.what, &args.name)?);
    Ok(())
}

/// What `navrl show WHAT NAME` prints; its first line is a comment that says what it is.
fn text(what: Showing, name: &str) -> anyhow::Result<String> {
    Ok(match what {
        Showing::Config => {
            let config = Config::find(name)?;
            format!(
                "# config {} resolved from {}: every default written out (navrl show config).\n\
                 # Save it under a new name, change `name` (it names the run directories) and train with --config FILE.\n{}",
                config.name,
                config.path.display(),
                config.to_toml_template()?
            )
        }
        Showing::World => {
            // Worlds have no resolved serialisation: the file as written, once it is known to load.
            let found = shipped::find(Kind::World, name)?;
            let world = World::parse(&found.path, &found.text)?;
            format!(
                "# world {}: the file {} as written (navrl show world; keys it omits take the defaults of docs/WORLDS.md).\n{}",
                world.name,
                found.path.display(),
                found.text
            )
        }
    })
}
