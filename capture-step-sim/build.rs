//! Embeds an rpath to the MuJoCo library that `setup-mujoco.sh` unpacks, so that
//! `cargo run`, `cargo test` and the installed binary find `libmujoco.so` without
//! `LD_LIBRARY_PATH`, whatever `CARGO_TARGET_DIR` is.
//!
//! The library directory is `MUJOCO_DYNAMIC_LINK_DIR` (which `mujoco-rs`'s own build
//! script needs anyway to link) or, if that is unset, `<workspace>/third_party/mujoco/lib`.
use std::path::PathBuf;

fn main() {
    println!("cargo::rerun-if-env-changed=MUJOCO_DYNAMIC_LINK_DIR");
    // Without the `mujoco` feature (the pendulum world only) nothing links MuJoCo.
    if std::env::var_os("CARGO_FEATURE_MUJOCO").is_none() {
        return;
    }
    let dir = match std::env::var_os("MUJOCO_DYNAMIC_LINK_DIR") {
        Some(dir) => PathBuf::from(dir),
        None => {
            let manifest =
                PathBuf::from(std::env::var_os("CARGO_MANIFEST_DIR").unwrap_or_default());
            manifest
                .join("..")
                .join("third_party")
                .join("mujoco")
                .join("lib")
        }
    };
    let dir = dir.canonicalize().unwrap_or(dir);
    println!("cargo::rustc-link-arg=-Wl,-rpath,{}", dir.display());
}
