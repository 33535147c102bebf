//! Output folders: checked before any simulation starts, replaced whole when written, so a
//! rerun never leaves stale figures or QP files mixed with new ones.
//!
//! An existing folder is refused unless `--force`; with it the folder is removed and created
//! again, but only if it holds nothing but what tremor-mpc writes (`.csv`, `.json`, `.png`,
//! `.svg`, `.md` files and folders of them), so a mistyped `--out` cannot delete other data.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// File extensions tremor-mpc writes into its output folders.
const OUTPUT_EXTENSIONS: [&str; 5] = ["csv", "json", "png", "svg", "md"];

/// An output folder, checked and not yet written.
#[derive(Debug, Clone)]
pub struct OutDir {
    path: PathBuf,
    replace: bool,
}

impl OutDir {
    /// Checks `path` (given by option `flag`) before anything is computed: a file there is an
    /// error; an existing folder is an error without `force`, and with it must hold only
    /// tremor-mpc's outputs.
    pub fn check(path: &Path, force: bool, flag: &str) -> Result<Self> {
        let replace = match std::fs::metadata(path) {
            Err(_) => false,
            Ok(m) if !m.is_dir() => bail!(
                "{flag} {}: is a file, not a folder; name a folder (it is created)",
                path.display()
            ),
            Ok(_) if !force => bail!(
                "{flag} {}: the folder exists; pass --force to replace it whole (its files \
                 would otherwise mix with the new ones), or name another",
                path.display()
            ),
            Ok(_) => {
                only_outputs(path, path, flag)?;
                true
            }
        };
        Ok(Self {
            path: path.to_path_buf(),
            replace,
        })
    }

    /// The folder's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Removes the old folder (if `check` found one) and creates it empty.
    pub fn create(&self) -> Result<&Path> {
        if self.replace {
            std::fs::remove_dir_all(&self.path)
                .with_context(|| format!("removing the old {}", self.path.display()))?;
        }
        std::fs::create_dir_all(&self.path)
            .with_context(|| format!("creating {}", self.path.display()))?;
        Ok(&self.path)
    }
}

/// Errors unless every entry under `dir` is a folder or a file with an output extension.
fn only_outputs(root: &Path, dir: &Path, flag: &str) -> Result<()> {
    let entries = std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))?;
    for entry in entries {
        let entry = entry.with_context(|| format!("reading {}", dir.display()))?;
        let path = entry.path();
        let kind = entry
            .file_type()
            .with_context(|| format!("reading {}", path.display()))?;
        let ours = path
            .extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| OUTPUT_EXTENSIONS.contains(&e));
        if kind.is_dir() {
            only_outputs(root, &path, flag)?;
        } else if !(kind.is_file() && ours) {
            bail!(
                "{flag} {}: not replaced with --force, as it holds {}, which tremor-mpc does \
                 not write (only .{} files); remove it yourself or name another folder",
                root.display(),
                path.display(),
                OUTPUT_EXTENSIONS.join(", .")
            );
        }
    }
    Ok(())
}

/// Errors if two output folders are the same path (one would replace the other).
pub fn distinct(a: &OutDir, b: &OutDir, flags: (&str, &str)) -> Result<()> {
    if a.path == b.path {
        bail!(
            "{} and {} name the same folder {}",
            flags.0,
            flags.1,
            a.path.display()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fresh(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("tremor-mpc-outdir-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    #[test]
    fn an_existing_folder_is_refused_without_force_and_replaced_whole_with_it() {
        let dir = fresh("replace");
        OutDir::check(&dir, false, "--out")
            .unwrap()
            .create()
            .unwrap();
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        std::fs::write(dir.join("sub/old.png"), "x").unwrap();
        std::fs::write(dir.join("summary.json"), "{}").unwrap();
        let e = OutDir::check(&dir, false, "--out").unwrap_err().to_string();
        assert!(e.contains("--force") && e.contains("exists"), "{e}");
        OutDir::check(&dir, true, "--out")
            .unwrap()
            .create()
            .unwrap();
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
    }

    #[test]
    fn foreign_files_and_files_in_place_of_the_folder_are_errors() {
        let dir = fresh("foreign");
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("thesis.tex"), "x").unwrap();
        let e = OutDir::check(&dir, true, "--out").unwrap_err().to_string();
        assert!(e.contains("thesis.tex"), "{e}");
        assert!(dir.join("thesis.tex").exists());
        let file = dir.join("thesis.tex");
        let e = OutDir::check(&file, true, "--dump-qp")
            .unwrap_err()
            .to_string();
        assert!(e.contains("--dump-qp") && e.contains("is a file"), "{e}");
        let a = OutDir::check(&dir.join("a"), false, "--out").unwrap();
        let e = distinct(&a, &a.clone(), ("--out", "--dump-qp")).unwrap_err();
        assert!(e.to_string().contains("same folder"));
    }
}
