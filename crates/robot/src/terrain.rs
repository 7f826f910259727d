//! Scenes: the named terrains, user scene files, and the model files they include.

use std::path::{Path, PathBuf};

/// The slope angle written in `models/slope.xml` (3 degrees, in radians),
/// which `slope:DEG` replaces.
const SLOPE_MARKER: &str = "euler=\"0 -0.0523599 0\"";

/// A terrain: one of the named scenes of `models/`, or a scene file.
#[derive(Clone, Debug, PartialEq)]
pub enum Terrain {
    /// The flat floor (`models/plain.xml`).
    Plain,
    /// The seesaw board on a pivot (`models/seesaw.xml`).
    Seesaw,
    /// A plane tilted uphill along the walking direction by this many degrees.
    Slope(f64),
    /// Any MJCF scene file that includes `bioloid.xml`.
    File(PathBuf),
}

impl Terrain {
    /// What a terrain is written as, for error messages.
    pub const EXPECTED: &'static str = "plain, seesaw, slope:DEG (DEG a number of degrees between -30 and 30), or the path of an MJCF scene file (.xml)";
}

impl std::str::FromStr for Terrain {
    type Err = String;

    /// Parses `plain`, `seesaw`, `slope:DEG` or the path of an `.xml` file.
    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "plain" => Ok(Terrain::Plain),
            "seesaw" => Ok(Terrain::Seesaw),
            _ if text.starts_with("slope:") => {
                let degrees = &text["slope:".len()..];
                match degrees.parse::<f64>() {
                    Ok(d) if d.is_finite() && d.abs() < 30.0 => Ok(Terrain::Slope(d)),
                    _ => Err(format!("terrain `{text}`: expected {}", Terrain::EXPECTED)),
                }
            }
            _ if text.ends_with(".xml") => Ok(Terrain::File(PathBuf::from(text))),
            _ => Err(format!(
                "unknown terrain `{text}`: expected {}",
                Terrain::EXPECTED
            )),
        }
    }
}

impl std::fmt::Display for Terrain {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Terrain::Plain => f.write_str("plain"),
            Terrain::Seesaw => f.write_str("seesaw"),
            Terrain::Slope(d) => write!(f, "slope:{d}"),
            Terrain::File(p) => write!(f, "{}", p.display()),
        }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terrain_names_parse_and_bad_ones_are_named() {
        assert_eq!("plain".parse::<Terrain>(), Ok(Terrain::Plain));
        assert_eq!("slope:3".parse::<Terrain>(), Ok(Terrain::Slope(3.0)));
        assert_eq!(
            "x/y.xml".parse::<Terrain>(),
            Ok(Terrain::File("x/y.xml".into()))
        );
        let err = "moon".parse::<Terrain>().unwrap_err();
        assert!(err.contains("unknown terrain `moon`"), "{err}");
        assert!("slope:steep"
            .parse::<Terrain>()
            .unwrap_err()
            .contains("slope:steep"));
    }
}
