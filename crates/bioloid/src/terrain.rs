//! The ground the robot stands on: the named terrains and scene files.

use std::path::PathBuf;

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
