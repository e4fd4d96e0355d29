//! Where a result comes from, stamped into every summary.json: granvdf's version, the git
//! commit it was built from (when built from a checkout), the command line of the call that
//! wrote it, and the scene's fingerprint (with its seed) and identity (without it, the key that
//! groups seeds of one scene).

use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// The provenance block of a summary.json (key `provenance`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    pub granvdf_version: String,
    /// `git rev-parse HEAD` at build time (None outside a checkout).
    pub git_commit: Option<String>,
    /// The command line of the call that wrote the file (a resumed run: the resume's).
    pub command: Vec<String>,
    /// FNV-1a of the scene as TOML, seed included (None for results without a scene).
    pub scene_fingerprint: Option<String>,
    /// FNV-1a of the scene as TOML with every `seed` key removed.
    pub scene_identity: Option<String>,
}

static COMMAND: OnceLock<Vec<String>> = OnceLock::new();

/// Sets the command line to record (the CLI passes its argv; otherwise the process's is used,
/// e.g. `python script.py` under Python). The first call wins.
pub fn set_command(args: Vec<String>) {
    let _ = COMMAND.set(args);
}

/// FNV-1a ([`granvdf_dem::checkpoint::fnv1a`], the checkpoints' hash) as 16 hex digits: stable
/// across runs and platforms.
fn fnv(text: &str) -> String {
    format!("{:016x}", granvdf_dem::checkpoint::fnv1a(text.as_bytes()))
}

/// The fingerprint and identity of a scene given as TOML text (a scene.toml, comments and
/// layout aside): the hashes of its canonical form with and without its `seed` keys.
///
/// ```
/// let (f1, i1) = granvdf::output::provenance::scene_hashes("name = \"a\"\nseed = 1\n");
/// let (f2, i2) = granvdf::output::provenance::scene_hashes("# a comment\nname = \"a\"\nseed = 2\n");
/// assert_ne!(f1, f2);
/// assert_eq!(i1, i2);
/// ```
pub fn scene_hashes(toml_text: &str) -> (String, String) {
    let mut v: toml::Value = toml_text
        .parse::<toml::Table>()
        .map(toml::Value::Table)
        .unwrap_or(toml::Value::String(toml_text.to_string()));
    let fingerprint = fnv(&v.to_string());
    fn strip(v: &mut toml::Value) {
        if let toml::Value::Table(t) = v {
            t.remove("seed");
            t.iter_mut().for_each(|(_, x)| strip(x));
        }
    }
    strip(&mut v);
    (fingerprint, fnv(&v.to_string()))
}

impl Provenance {
    /// This build and call, for a result of the scene `scene_toml` (None: no scene).
    pub fn current(scene_toml: Option<&str>) -> Provenance {
        let (scene_fingerprint, scene_identity) = scene_toml.map(scene_hashes).unzip();
        Provenance {
            granvdf_version: env!("CARGO_PKG_VERSION").to_string(),
            git_commit: option_env!("GRANVDF_GIT_COMMIT").map(String::from),
            command: COMMAND
                .get()
                .cloned()
                .unwrap_or_else(|| std::env::args().collect()),
            scene_fingerprint,
            scene_identity,
        }
    }

    /// Inserts this block as `provenance` into a summary (a JSON object; anything else is left
    /// as it is).
    pub fn stamp(&self, summary: &mut serde_json::Value) {
        if let (Some(o), Ok(p)) = (summary.as_object_mut(), serde_json::to_value(self)) {
            o.insert("provenance".into(), p);
        }
    }
}
