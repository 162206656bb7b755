//! Shared helpers of the integration tests (not a test itself).
#![allow(dead_code)]

use std::path::{Path, PathBuf};

/// The shipped NimbRo-OP2-class robot folder.
pub fn robot_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("robots")
        .join("nimbro-op2-class")
}

/// A copy of the shipped robot in a fresh temporary folder, with `edit(file name, text)`
/// applied to each of its three files.
pub fn edited_robot(edit: impl Fn(&str, String) -> String) -> tempfile::TempDir {
    let dir = tempfile::tempdir().expect("temporary folder");
    for name in ["robot.xml", "joints.toml", "config.toml"] {
        let text = std::fs::read_to_string(robot_dir().join(name)).expect("shipped robot file");
        std::fs::write(dir.path().join(name), edit(name, text)).expect("write robot file");
    }
    dir
}

/// `config` (a robot's config.toml) written to `path` under the header that `fit` writes,
/// naming `logs/in-place.csv` as its log: a layer the provenance counts as fitted.
pub fn write_fitted_layer(path: &Path, config: &Path) {
    let config = std::fs::read_to_string(config).expect("config");
    std::fs::write(
        path,
        format!(
            "{}logs/in-place.csv.\n{config}",
            capture_step_fit::FITTED_HEADER
        ),
    )
    .expect("write");
}
