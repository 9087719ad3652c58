//! `sph-verify scene FILE.toml`: run a user scene from a TOML file.
//!
//! HOOK (to be implemented by the scene/solver owner): the CLI calls [`run_scene`] and prints
//! an `Err` as `error: <message>` with exit code 1.

use std::path::Path;

/// Run the scene described by the TOML file `path`, writing its output under `out_dir`;
/// `progress` says whether progress bars may be shown (see [`crate::progress::bar`]).
pub fn run_scene(path: &Path, out_dir: &Path, progress: bool) -> Result<(), String> {
    let _ = (path, out_dir, progress);
    Err("not yet implemented".to_owned())
}
