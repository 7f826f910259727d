//! The model files a scene is built from: `bioloid.xml` and the scenes of
//! the named terrains ([`Terrain`]), or a user's scene file.

use crate::Terrain;
use std::path::{Path, PathBuf};

/// The slope angle written in `models/slope.xml` (3 degrees, in radians),
/// which `slope:DEG` replaces.
const SLOPE_MARKER: &str = "euler=\"0 -0.0523599 0\"";

/// The project's model files (`bioloid.xml` and the scenes), by file name.
/// The `biped` binary embeds them, so it runs from any directory; tests read
/// them from `models/`.
#[derive(Clone, Debug, Default)]
pub struct ModelFiles {
    files: Vec<(String, String)>,
}

impl ModelFiles {
    /// From (file name, contents) pairs.
    pub fn new(files: impl IntoIterator<Item = (String, String)>) -> Self {
        ModelFiles {
            files: files.into_iter().collect(),
        }
    }

    /// Reads every `.xml` file of a directory.
    ///
    /// # Errors
    /// The I/O error, naming the directory or file.
    pub fn from_dir(dir: &Path) -> Result<Self, String> {
        let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let mut files = Vec::new();
        for entry in entries {
            let path = entry.map_err(|e| format!("{}: {e}", dir.display()))?.path();
            if path.extension().is_some_and(|e| e == "xml") {
                let text = std::fs::read_to_string(&path)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                let name = path
                    .file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned();
                files.push((name, text));
            }
        }
        files.sort();
        Ok(ModelFiles { files })
    }

    /// The `models/` directory of this source tree (for tests and tools).
    pub fn source_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models")
    }

    /// Contents of a file, by name.
    pub fn get(&self, name: &str) -> Option<&str> {
        self.files
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, t)| t.as_str())
    }

    /// Every file, as (name, contents).
    pub fn iter(&self) -> impl Iterator<Item = (&str, &str)> {
        self.files.iter().map(|(n, t)| (n.as_str(), t.as_str()))
    }

    /// The scene text of a terrain, the name it is compiled under, and the
    /// directory its includes resolve against.
    ///
    /// # Errors
    /// A missing model file or unreadable scene file, named.
    pub fn scene(&self, terrain: &Terrain) -> Result<(String, String, PathBuf), String> {
        let named = |name: &str| {
            self.get(name)
                .map(str::to_string)
                .ok_or_else(|| format!("model file {name} is missing from the model files"))
        };
        let here = PathBuf::from(".");
        match terrain {
            Terrain::Plain => Ok((named("plain.xml")?, "plain.xml".into(), here)),
            Terrain::Seesaw => Ok((named("seesaw.xml")?, "seesaw.xml".into(), here)),
            Terrain::Slope(degrees) => {
                let text = named("slope.xml")?;
                if !text.contains(SLOPE_MARKER) {
                    return Err(format!(
                        "slope.xml no longer contains {SLOPE_MARKER}, the angle slope:DEG replaces"
                    ));
                }
                let angle = format!("euler=\"0 {:.7} 0\"", -degrees.to_radians());
                Ok((text.replace(SLOPE_MARKER, &angle), "slope.xml".into(), here))
            }
            Terrain::File(path) => {
                let text = std::fs::read_to_string(path)
                    .map_err(|e| format!("scene file {}: {e}", path.display()))?;
                let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
                let name = path
                    .file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned();
                Ok((text, name, dir))
            }
        }
    }
}
