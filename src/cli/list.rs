//! `navrl list`: the configs and worlds available by name, with where each comes from.

use clap::{Args, ValueEnum};

use crate::shipped::{self, Kind, Source};

/// What to list.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Listing {
    /// Agent configs (`--config NAME`).
    Configs,
    /// Worlds (`--world NAME`, `world = "NAME"`).
    Worlds,
}

/// Arguments of `navrl list`.
#[derive(Debug, Args)]
pub struct ListArgs {
    /// What to list (default: both).
    #[arg(value_enum)]
    pub what: Option<Listing>,
}

/// Runs `navrl list`.
pub fn run(args: ListArgs) -> anyhow::Result<()> {
    let kinds: &[Kind] = match args.what {
        Some(Listing::Configs) => &[Kind::Config],
        Some(Listing::Worlds) => &[Kind::World],
        None => &[Kind::Config, Kind::World],
    };
    for (i, &kind) in kinds.iter().enumerate() {
        if i > 0 {
            println!();
        }
        print!("{}", table(kind, &shipped::list(kind)?));
    }
    Ok(())
}

/// The listing of `entries` of `kind`: a heading that says how names are looked up,
/// then one aligned line per entry (name, where it comes from, description).
fn table(kind: Kind, entries: &[shipped::Entry]) -> String {
    let origin = |e: &shipped::Entry| match (&e.found.source, e.hides_shipped) {
        (Source::Embedded(..), _) => "shipped".to_string(),
        (Source::File(_), true) => format!("{} (over the shipped one)", e.found.path.display()),
        (Source::File(_), false) => e.found.path.display().to_string(),
    };
    let name_width = entries.iter().map(|e| e.name.chars().count()).max().unwrap_or(0);
    let origin_width = entries.iter().map(|e| origin(e).chars().count()).max().unwrap_or(0);
    let mut out = format!(
        "{dir} (a name is looked for as ./NAME.toml, then ./{dir}/NAME.toml, then among the shipped {noun}s):\n",
        dir = kind.dir(),
        noun = kind.noun()
    );
    for e in entries {
        let line = format!("  {:name_width$}  {:origin_width$}  {}", e.name, origin(e), e.description);
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}
