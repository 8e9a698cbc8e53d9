//! Choosing a plant: `physical` (models/blimp.xml, the default), `gazebo`
//! (models/blimp-gazebo.xml, the authors' Gazebo vehicle as it ran) or a
//! path to any MJCF file the plugin accepts. The plant's name is what the
//! model declares (`<text name="plant">`), so a copy of a bundled file
//! edited elsewhere still says which plant it started from, and results,
//! logs and policy folders carry that name.

use std::path::{Path, PathBuf};

/// A plant as the user names it.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlantSpec {
    #[default]
    Physical,
    Gazebo,
    /// Any MJCF model file.
    Path(PathBuf),
}

/// The bundled plants: name, model file under models/, one line for help.
pub const BUNDLED: [(&str, &str, &str); 2] = [
    ("physical", "blimp.xml", "the identified, literature-founded blimp (default)"),
    ("gazebo", "blimp-gazebo.xml", "the authors' Gazebo vehicle as it ran, quirks included"),
];

/// A bundled model file: under CARGO_MANIFEST_DIR/models, else ./models.
pub fn bundled_model_path(file: &str) -> PathBuf {
    let built = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("models").join(file);
    if built.is_file() {
        built
    } else {
        PathBuf::from("models").join(file)
    }
}

impl PlantSpec {
    /// The model file of this plant.
    pub fn model_path(&self) -> PathBuf {
        match self {
            PlantSpec::Physical => bundled_model_path(BUNDLED[0].1),
            PlantSpec::Gazebo => bundled_model_path(BUNDLED[1].1),
            PlantSpec::Path(p) => p.clone(),
        }
    }

    /// How the user would write it back (`physical`, `gazebo`, the path).
    pub fn label(&self) -> String {
        match self {
            PlantSpec::Physical => "physical".into(),
            PlantSpec::Gazebo => "gazebo".into(),
            PlantSpec::Path(p) => p.display().to_string(),
        }
    }

    /// The plant a model file is: a bundled one when the path is a bundled
    /// model, else the path.
    pub fn from_model_path(path: &Path) -> PlantSpec {
        for (k, (_, file, _)) in BUNDLED.iter().enumerate() {
            let bundled = bundled_model_path(file);
            let same = match (std::fs::canonicalize(path), std::fs::canonicalize(&bundled)) {
                (Ok(a), Ok(b)) => a == b,
                _ => path == bundled,
            };
            if same {
                return if k == 0 { PlantSpec::Physical } else { PlantSpec::Gazebo };
            }
        }
        PlantSpec::Path(path.to_path_buf())
    }
}

impl std::str::FromStr for PlantSpec {
    type Err = String;
    /// `physical`, `gazebo`, or a path to an MJCF file (it must end in .xml
    /// or contain a path separator, so a misspelt name is an error, not a
    /// missing file).
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "physical" => Ok(PlantSpec::Physical),
            "gazebo" => Ok(PlantSpec::Gazebo),
            _ if s.ends_with(".xml") || s.contains('/') || s.contains(std::path::MAIN_SEPARATOR) => {
                Ok(PlantSpec::Path(PathBuf::from(s)))
            }
            _ => Err(format!("unknown plant '{s}': use physical, gazebo or the path of an MJCF file (.xml)")),
        }
    }
}

impl std::fmt::Display for PlantSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.label())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_paths_parse() {
        assert_eq!("physical".parse::<PlantSpec>().unwrap(), PlantSpec::Physical);
        assert_eq!("gazebo".parse::<PlantSpec>().unwrap(), PlantSpec::Gazebo);
        assert_eq!("my/blimp.xml".parse::<PlantSpec>().unwrap(), PlantSpec::Path("my/blimp.xml".into()));
        let e = "gazeb".parse::<PlantSpec>().unwrap_err();
        assert!(e.contains("unknown plant 'gazeb'") && e.contains("physical, gazebo"), "{e}");
        assert!(PlantSpec::Gazebo.model_path().ends_with("models/blimp-gazebo.xml"));
        assert_eq!(PlantSpec::from_model_path(&PlantSpec::Gazebo.model_path()), PlantSpec::Gazebo);
        assert_eq!(PlantSpec::from_model_path(&PlantSpec::Physical.model_path()), PlantSpec::Physical);
        assert_eq!(PlantSpec::from_model_path(Path::new("/tmp/x.xml")), PlantSpec::Path("/tmp/x.xml".into()));
    }
}
