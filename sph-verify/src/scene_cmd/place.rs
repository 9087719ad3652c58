//! Where a scene run writes, without losing an earlier result: each folder is filled under a
//! fresh hidden name (`.tmp-<name>-<pid>/`) and moved into place only at the end, as
//! `<name>/` if the run completed or as `<name>.failed/` beside it if not, so a failed or
//! interrupted run never replaces a completed one, and the frames of an earlier run never
//! mix with new ones (a fresh folder holds only this run's files).

use std::fs;
use std::io;
use std::path::{Path, PathBuf};

/// A folder being written, published under `parent/<name>` (see the module documentation).
#[derive(Debug)]
pub struct Staging {
    /// The hidden folder the run writes into.
    pub dir: PathBuf,
    parent: PathBuf,
    name: String,
}

impl Staging {
    /// Check that `parent` is (or can be created as) a writable directory, by creating the
    /// staging folder in it; the error names the path and the reason. `what` says which
    /// folder it is in the message (`--out`, `[output] directory`).
    pub fn create(parent: &Path, name: &str, what: &str) -> Result<Staging, String> {
        let shown = parent.display();
        if parent.exists() && !parent.is_dir() {
            return Err(format!("{what} folder {shown}: exists and is not a directory"));
        }
        fs::create_dir_all(parent).map_err(|e| format!("{what} folder {shown}: cannot create it: {e}"))?;
        let dir = parent.join(format!(".tmp-{name}-{}", std::process::id()));
        if dir.exists() {
            remove_any(&dir)
                .map_err(|e| format!("{what} folder {shown}: cannot clear {}: {e}", dir.display()))?;
        }
        fs::create_dir(&dir).map_err(|e| format!("{what} folder {shown}: not writable: {e}"))?;
        Ok(Staging {
            dir,
            parent: parent.to_path_buf(),
            name: name.to_owned(),
        })
    }

    /// Where a completed run ends up: `parent/<name>`.
    pub fn dest(&self) -> PathBuf {
        self.parent.join(&self.name)
    }

    /// Where a failed or interrupted run ends up: `parent/<name>.failed`.
    pub fn failed_dest(&self) -> PathBuf {
        self.parent.join(format!("{}.failed", self.name))
    }

    /// Whether `other` stages into the same parent folder (same directory on disk).
    pub fn same_parent(&self, other: &Path) -> bool {
        match (fs::canonicalize(&self.parent), fs::canonicalize(other)) {
            (Ok(a), Ok(b)) => a == b,
            _ => false,
        }
    }

    /// Move the folder into place: [`Staging::dest`] if `completed`, else
    /// [`Staging::failed_dest`] (which then replaces an earlier failed run, never a
    /// completed one). Returns where it went.
    pub fn publish(self, completed: bool) -> Result<PathBuf, String> {
        let dest = if completed {
            self.dest()
        } else {
            self.failed_dest()
        };
        replace_dir(&self.dir, &dest, &self.name)
            .map_err(|e| format!("cannot move {} to {}: {e}", self.dir.display(), dest.display()))?;
        Ok(dest)
    }

    /// Remove the folder (nothing worth keeping was written).
    pub fn discard(self) {
        let _ = fs::remove_dir_all(&self.dir);
    }
}

/// Replace `dest` by `src` without a moment where neither exists under a known name: rename
/// `dest` aside (`.old-<name>-<pid>`), rename `src` in, then remove the aside copy. If the
/// rename in fails, the aside copy is renamed back.
pub fn replace_dir(src: &Path, dest: &Path, name: &str) -> io::Result<()> {
    let parent = dest.parent().unwrap_or(Path::new("."));
    let aside = parent.join(format!(".old-{name}-{}", std::process::id()));
    let had_old = dest.symlink_metadata().is_ok();
    if had_old {
        if aside.symlink_metadata().is_ok() {
            remove_any(&aside)?;
        }
        fs::rename(dest, &aside)?;
    }
    if let Err(e) = fs::rename(src, dest) {
        if had_old {
            let _ = fs::rename(&aside, dest);
        }
        return Err(e);
    }
    if had_old {
        remove_any(&aside)?;
    }
    Ok(())
}

fn remove_any(p: &Path) -> io::Result<()> {
    if p.symlink_metadata()?.is_dir() {
        fs::remove_dir_all(p)
    } else {
        fs::remove_file(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::unique_temp_dir;

    fn staged(root: &Path, name: &str, text: &str) -> Staging {
        let s = Staging::create(root, name, "--out").unwrap();
        fs::write(s.dir.join("a.txt"), text).unwrap();
        s
    }

    fn hidden(root: &Path) -> Vec<String> {
        fs::read_dir(root)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect()
    }

    /// A completed run replaces the earlier completed result whole (no file of the old one
    /// is left); a failed one goes beside it and leaves it untouched.
    #[test]
    fn failed_run_goes_beside_a_completed_result_and_never_replaces_it() {
        let root = unique_temp_dir("place-publish").unwrap();
        let first = staged(&root, "s", "one");
        fs::write(first.dir.join("old_only.txt"), "x").unwrap();
        assert_eq!(first.publish(true).unwrap(), root.join("s"));
        assert_eq!(staged(&root, "s", "two").publish(true).unwrap(), root.join("s"));
        assert_eq!(fs::read_to_string(root.join("s/a.txt")).unwrap(), "two");
        assert!(
            !root.join("s/old_only.txt").exists(),
            "stale file of the earlier run"
        );

        assert_eq!(
            staged(&root, "s", "bad").publish(false).unwrap(),
            root.join("s.failed")
        );
        assert_eq!(fs::read_to_string(root.join("s/a.txt")).unwrap(), "two");
        assert_eq!(fs::read_to_string(root.join("s.failed/a.txt")).unwrap(), "bad");
        assert!(hidden(&root).is_empty(), "{:?}", hidden(&root));
        fs::remove_dir_all(&root).unwrap();
    }

    /// When moving the new folder in fails, the earlier result is put back.
    #[test]
    fn replace_dir_restores_the_old_folder_when_the_rename_in_fails() {
        let root = unique_temp_dir("place-restore").unwrap();
        fs::create_dir(root.join("s")).unwrap();
        fs::write(root.join("s/a.txt"), "kept").unwrap();
        let missing = root.join(".tmp-never-written");
        assert!(replace_dir(&missing, &root.join("s"), "s").is_err());
        assert_eq!(fs::read_to_string(root.join("s/a.txt")).unwrap(), "kept");
        assert!(hidden(&root).is_empty(), "{:?}", hidden(&root));
        fs::remove_dir_all(&root).unwrap();
    }

    /// An output folder that is a file, or lies under a file, is refused with its path.
    #[test]
    fn out_folder_that_is_not_a_directory_is_named() {
        let root = unique_temp_dir("place-check").unwrap();
        let file = root.join("f");
        fs::write(&file, "").unwrap();
        let e = Staging::create(&file, "s", "--out").unwrap_err();
        assert!(
            e.contains(&file.display().to_string()) && e.contains("not a directory"),
            "{e}"
        );
        let under = file.join("sub");
        let e = Staging::create(&under, "s", "--out").unwrap_err();
        assert!(
            e.contains(&under.display().to_string()) && e.contains("cannot create"),
            "{e}"
        );
        fs::remove_dir_all(&root).unwrap();
    }
}
