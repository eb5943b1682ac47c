//! The configs and worlds that ship with navrl, and finding one by name.
//!
//! `build.rs` builds every `configs/*.toml` and `worlds/*.toml` into the
//! binary, so an installed `navrl` works from any folder. A name is looked for
//! on disk first, so that a user's file (or an edited source tree) wins over
//! the shipped copy of the same name.

use std::fmt;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

mod generated {
    include!(concat!(env!("OUT_DIR"), "/shipped.rs"));
}

/// What a file holds: an agent config or a world.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// An agent config (`configs/`).
    Config,
    /// A world (`worlds/`).
    World,
}

impl Kind {
    /// The folder files of this kind live in: `configs` or `worlds`.
    pub fn dir(self) -> &'static str {
        match self {
            Kind::Config => "configs",
            Kind::World => "worlds",
        }
    }

    /// `config` or `world`, for messages.
    pub fn noun(self) -> &'static str {
        match self {
            Kind::Config => "config",
            Kind::World => "world",
        }
    }

    /// Every shipped file of this kind as (name, text), sorted by name.
    pub fn shipped(self) -> &'static [(&'static str, &'static str)] {
        match self {
            Kind::Config => generated::CONFIGS,
            Kind::World => generated::WORLDS,
        }
    }

    /// The text of the shipped file `name` (a stem, e.g. `circuit`).
    pub fn shipped_text(self, name: &str) -> Option<&'static str> {
        self.shipped().iter().find(|(n, _)| *n == name).map(|(_, text)| *text)
    }

    /// The names of the shipped files, comma-separated (for messages).
    fn shipped_names(self) -> String {
        self.shipped().iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
    }
}

/// Where the text of a config or world came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Source {
    /// Built into the binary: the shipped file of this kind and name.
    Embedded(Kind, String),
    /// A file on disk, as an absolute path.
    File(PathBuf),
}

impl Source {
    /// The source of `path` read from disk (made absolute against the current directory).
    pub fn file(path: &Path) -> Source {
        Source::File(std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf()))
    }
}

/// `embedded:NAME` or `path:/abs/file.toml`: what a run's `config.toml` records.
impl fmt::Display for Source {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Source::Embedded(_, name) => write!(f, "embedded:{name}"),
            Source::File(path) => write!(f, "path:{}", path.display()),
        }
    }
}

/// A config or world file found by [`find`].
#[derive(Debug, Clone)]
pub struct Found {
    /// The name messages use: the path as found, or `<embedded>/DIR/NAME.toml`.
    pub path: PathBuf,
    /// Where the text came from.
    pub source: Source,
    /// The file's text.
    pub text: String,
}

impl Found {
    fn read(path: &Path) -> Result<Found> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io("reading", path, e))?;
        Ok(Found { path: path.to_path_buf(), source: Source::file(path), text })
    }

    fn shipped(kind: Kind, name: &str, text: &str) -> Found {
        let path = Path::new("<embedded>").join(kind.dir()).join(format!("{name}.toml"));
        Found { path, source: Source::Embedded(kind, name.to_string()), text: text.to_string() }
    }
}

/// Whether `s` names a path rather than a config or world by name.
fn is_path(s: &str) -> bool {
    s.contains('/') || s.contains(std::path::MAIN_SEPARATOR)
}

/// Finds the config or world `name_or_path`.
///
/// Anything with a `/` is a path, read as given. A name `NAME` or `NAME.toml`
/// is looked for as `./NAME.toml`, then `./DIR/NAME.toml` (`DIR` is `configs`
/// or `worlds`), then among the shipped files; the first that exists is used.
pub fn find(kind: Kind, name_or_path: &str) -> Result<Found> {
    if is_path(name_or_path) {
        return Found::read(Path::new(name_or_path));
    }
    let name = name_or_path.strip_suffix(".toml").unwrap_or(name_or_path);
    if name.trim().is_empty() {
        let example = kind.shipped().first().map_or("NAME", |(n, _)| *n);
        return Err(Error::Argument(format!("{} name is empty: give a name such as `{example}` or a path", kind.noun())));
    }
    let file = format!("{name}.toml");
    for candidate in [PathBuf::from(&file), Path::new(kind.dir()).join(&file)] {
        if candidate.is_file() {
            return Found::read(&candidate);
        }
    }
    match kind.shipped_text(name) {
        Some(text) => Ok(Found::shipped(kind, name, text)),
        None => Err(Error::Argument(format!(
            "{noun} `{name_or_path}` not found: no {file} or {dir}/{file} in this folder and no shipped {noun} of that name \
             (shipped {noun}s: {names}; see `navrl list {dir}`)",
            noun = kind.noun(),
            dir = kind.dir(),
            names = kind.shipped_names(),
        ))),
    }
}

/// A config or world that [`list`] shows.
#[derive(Debug, Clone)]
pub struct Entry {
    /// Its name (the file stem), what [`find`] takes.
    pub name: String,
    /// The file [`find`] uses for the name.
    pub found: Found,
    /// Whether a file on disk hides a shipped one of the same name.
    pub hides_shipped: bool,
    /// Its one-line description ([`description`]).
    pub description: String,
}

/// Every config or world available by name: the `*.toml` files in `./DIR`
/// and the shipped ones that no such file hides, sorted by name. (`./NAME.toml`
/// is looked for too, but a folder's loose files are not listed: they could be either kind.)
pub fn list(kind: Kind) -> Result<Vec<Entry>> {
    let dir = Path::new(kind.dir());
    let mut entries = Vec::new();
    if dir.is_dir() {
        for e in std::fs::read_dir(dir).map_err(|e| Error::io("listing", dir, e))? {
            let path = e.map_err(|e| Error::io("listing", dir, e))?.path();
            let stem = path.file_stem().and_then(|s| s.to_str()).map(str::to_owned);
            let (Some(name), true) = (stem, path.is_file() && path.extension().is_some_and(|x| x == "toml")) else {
                continue;
            };
            let found = Found::read(&path)?;
            entries.push(Entry {
                description: description(&name, &found.text),
                hides_shipped: kind.shipped_text(&name).is_some(),
                name,
                found,
            });
        }
    }
    for (name, text) in kind.shipped() {
        if !entries.iter().any(|e| e.name == *name) {
            let found = Found::shipped(kind, name, text);
            entries.push(Entry { name: name.to_string(), description: description(name, text), hides_shipped: false, found });
        }
    }
    entries.sort_by(|a, b| a.name.cmp(&b.name));
    Ok(entries)
}

/// Longest description [`description`] gives before it cuts at a word, in characters.
const DESCRIPTION_MAX: usize = 100;

/// The one-line description of the file `name` with text `text`: its top-level
/// `description` key (worlds may have one), else the first sentence of its
/// leading comment block, without a leading `NAME: `; empty when it has neither.
pub fn description(name: &str, text: &str) -> String {
    let key = text.parse::<toml::Table>().ok().and_then(|t| t.get("description").and_then(|v| v.as_str()).map(str::to_owned));
    let line = key.unwrap_or_else(|| {
        let comments: Vec<&str> =
            text.lines().map(str::trim).take_while(|l| l.starts_with('#')).map(|l| l.trim_start_matches('#').trim()).collect();
        let block = comments.join(" ");
        match block.find(". ") {
            Some(end) => block[..=end].to_string(),
            None => block,
        }
    });
    let line = line.split_whitespace().collect::<Vec<_>>().join(" ");
    let line = line.strip_prefix(&format!("{name}: ")).map(str::to_owned).unwrap_or(line);
    if line.chars().count() <= DESCRIPTION_MAX {
        return line;
    }
    let cut: String = line.chars().take(DESCRIPTION_MAX).collect();
    let cut = cut.rsplit_once(' ').map_or(cut.as_str(), |(head, _)| head);
    format!("{cut} …")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_file_is_built_in() {
        // The build script embeds exactly the files of the source tree, by stem.
        for kind in [Kind::Config, Kind::World] {
            let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(kind.dir());
            let mut on_disk: Vec<String> = std::fs::read_dir(&dir)
                .unwrap()
                .map(|e| e.unwrap().path())
                .filter(|p| p.extension().is_some_and(|x| x == "toml"))
                .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
                .collect();
            on_disk.sort();
            let shipped: Vec<String> = kind.shipped().iter().map(|(n, _)| n.to_string()).collect();
            assert_eq!(shipped, on_disk, "{}", kind.dir());
            for (name, text) in kind.shipped() {
                let file = std::fs::read_to_string(dir.join(format!("{name}.toml"))).unwrap();
                assert_eq!(*text, file, "{name}");
            }
        }
    }

    #[test]
    fn source_records_name_or_absolute_path() {
        assert_eq!(Source::Embedded(Kind::Config, "quick".into()).to_string(), "embedded:quick");
        let s = Source::file(Path::new("configs/q.toml")).to_string();
        assert!(s.starts_with("path:/") && s.ends_with("configs/q.toml"), "{s}");
    }

    #[test]
    fn description_is_the_key_or_the_first_sentence_of_the_comments() {
        let text = "# quick: a small agent that\n# learns fast. More detail.\n\n[env]\n";
        assert_eq!(description("quick", text), "a small agent that learns fast.");
        assert_eq!(description("other", text), "quick: a small agent that learns fast.");
        let world = "# A comment.\nname = \"w\"\ndescription = \"An  empty room\"\n";
        assert_eq!(description("w", world), "An empty room");
        assert_eq!(description("w", "[env]\n# not leading\n"), "");
        let long = format!("# {}", "word ".repeat(100));
        let d = description("x", &long);
        assert!(d.ends_with(" …") && d.chars().count() <= DESCRIPTION_MAX + 2, "{d}");
    }

    #[test]
    fn unknown_name_lists_the_shipped_files() {
        let msg = find(Kind::Config, "no_such_agent").unwrap_err().to_string();
        assert!(msg.contains("config `no_such_agent` not found"), "{msg}");
        assert!(msg.contains("no_such_agent.toml or configs/no_such_agent.toml"), "{msg}");
        assert!(msg.contains("simple_rainbow") && msg.contains("quick"), "{msg}");
        let msg = find(Kind::World, "").unwrap_err().to_string();
        assert!(msg.contains("world name is empty"), "{msg}");
    }

    #[test]
    fn a_path_is_read_as_given() {
        let msg = find(Kind::World, "nowhere/circuit").unwrap_err().to_string();
        assert!(msg.starts_with("reading nowhere/circuit: "), "{msg}");
    }
}
