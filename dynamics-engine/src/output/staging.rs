//! The result folder of a run (`--out DIR`), written all or nothing (docs/cli.md, "All or nothing").
//!
//! A run writes into a fresh folder beside `DIR` (`.NAME.partial-PID`, same parent, so the same file
//! system) and only a finished run's folder is renamed onto `DIR`. An existing `DIR` is first moved aside
//! (`.NAME.old-PID`), the new folder renamed in, then the old one removed; if the second rename fails the
//! old folder is put back. A failed run replaces `DIR` the same way with a folder that holds only `FAILED`
//! (the error line), and, for a run whose integration stopped part-way, the outputs up to the stop in
//! `DIR/partial/`. So `DIR` holds either one finished run's outputs, or a `FAILED` marker, never a mix of
//! two runs. A killed process leaves its `.NAME.partial-PID` beside `DIR`, never a half-written `DIR`.
//!
//! `DIR` is replaced only when it is absent, empty, or holds nothing but the names a run writes
//! ([`RESULT_ENTRIES`]): a folder with anything else in it is refused before the run starts, so a
//! mistyped `--out` never deletes a user's files.
use super::atomic::{remove_if_present, sibling, swap_in};
use super::run_dir::OutputError;
use std::path::{Path, PathBuf};

/// The top-level entries of a result folder: what a run writes and what a failed run leaves.
pub const RESULT_ENTRIES: [&str; 8] = [
    "timeseries.csv",
    "steps.csv",
    "summary.json",
    "figures",
    "surfaces",
    "recovery",
    "FAILED",
    "partial",
];

/// The marker file of a failed run.
pub const FAILED: &str = "FAILED";

/// A run's result folder being written (module doc). Dropped without [`Staging::commit`] or
/// [`Staging::fail`] (a panic), it removes its partial folder and leaves `DIR` as it was.
#[derive(Debug)]
pub struct Staging {
    target: PathBuf,
    partial: Option<PathBuf>,
}

fn io_at(dir: &Path) -> impl Fn(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io {
        dir: dir.to_path_buf(),
        source,
    }
}

/// Refuse a `target` that is not absent, an empty folder or a previous result folder.
fn check_replaceable(target: &Path) -> Result<(), OutputError> {
    let refuse = |why: String| OutputError::NotResultDir {
        dir: target.to_path_buf(),
        why,
    };
    if target.file_name().is_none() {
        return Err(refuse(
            "names no folder (give a folder path such as out/run1)".into(),
        ));
    }
    let meta = match std::fs::symlink_metadata(target) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(io_at(target)(e)),
    };
    if meta.file_type().is_symlink() {
        return Err(refuse(
            "is a symbolic link; give the folder it points to".into(),
        ));
    }
    if !meta.is_dir() {
        return Err(refuse("is a file, not a folder".into()));
    }
    for entry in std::fs::read_dir(target).map_err(io_at(target))? {
        let entry = entry.map_err(io_at(target))?;
        let name = entry.file_name();
        if !RESULT_ENTRIES.iter().any(|k| name == *k) {
            return Err(refuse(format!(
                "holds '{}', which is not an output of a run; a run replaces the whole folder, so give a new or empty one",
                name.to_string_lossy()
            )));
        }
    }
    Ok(())
}

impl Staging {
    /// Check that `target` may be replaced (module doc) and create the partial folder beside it
    /// (and `target`'s parent folders if needed).
    pub fn begin(target: &Path) -> Result<Staging, OutputError> {
        check_replaceable(target)?;
        let partial = sibling(target, "partial");
        if let Some(parent) = partial.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(io_at(parent))?;
        }
        remove_if_present(&partial).map_err(io_at(&partial))?;
        std::fs::create_dir(&partial).map_err(io_at(&partial))?;
        Ok(Staging {
            target: target.to_path_buf(),
            partial: Some(partial),
        })
    }

    /// Where the run writes its outputs.
    pub fn path(&self) -> &Path {
        self.partial.as_deref().unwrap_or(&self.target)
    }

    /// The run finished: its outputs replace `target`.
    pub fn commit(mut self) -> Result<(), OutputError> {
        let Some(partial) = self.partial.take() else {
            return Ok(());
        };
        swap_in(&partial, &self.target, &sibling(&self.target, "old")).map_err(|e| {
            let _ = std::fs::remove_dir_all(&partial);
            io_at(&self.target)(e)
        })
    }

    /// The run failed with `error`: `target` is replaced by a folder holding only `FAILED` (the error
    /// and a newline) and, when `keep_partial`, the outputs written so far in `partial/`.
    pub fn fail(mut self, error: &str, keep_partial: bool) -> Result<(), OutputError> {
        let Some(partial) = self.partial.take() else {
            return Ok(());
        };
        let failed = sibling(&self.target, "failed");
        let result = (|| {
            remove_if_present(&failed)?;
            std::fs::create_dir(&failed)?;
            std::fs::write(failed.join(FAILED), format!("{error}\n"))?;
            if keep_partial {
                std::fs::rename(&partial, failed.join("partial"))?;
            }
            swap_in(&failed, &self.target, &sibling(&self.target, "old"))
        })();
        let _ = remove_if_present(&partial);
        if result.is_err() {
            let _ = remove_if_present(&failed);
        }
        result.map_err(io_at(&self.target))
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if let Some(p) = self.partial.take() {
            let _ = std::fs::remove_dir_all(p);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use test_support::{sorted_names as names, temp_dir};

    /// `root/out` holding an earlier run's `files`, each with the text `old`.
    fn previous_result(root: &Path, files: &[&str]) -> PathBuf {
        let out = root.join("out");
        std::fs::create_dir(&out).unwrap();
        for f in files {
            std::fs::write(out.join(f), "old").unwrap();
        }
        out
    }

    #[test]
    fn commit_replaces_a_previous_result_wholly_and_leaves_nothing_beside_it() {
        let tmp = temp_dir("staging-commit");
        let root = tmp.path();
        let out = previous_result(root, &["summary.json", "steps.csv"]);
        let s = Staging::begin(&out).unwrap();
        assert_eq!(s.path().parent(), Some(root));
        std::fs::write(s.path().join("summary.json"), "new").unwrap();
        s.commit().unwrap();
        assert_eq!(names(&out), ["summary.json"]);
        assert_eq!(
            std::fs::read_to_string(out.join("summary.json")).unwrap(),
            "new"
        );
        assert_eq!(names(root), ["out"]);
    }

    #[test]
    fn fail_leaves_only_the_marker_and_optionally_the_partial_outputs() {
        let tmp = temp_dir("staging-fail");
        let root = tmp.path();
        let out = previous_result(root, &["summary.json"]);
        for (error, keep_partial, listing) in [
            ("it broke", false, &["FAILED"][..]),
            ("stopped", true, &["FAILED", "partial"]),
        ] {
            let s = Staging::begin(&out).unwrap();
            std::fs::write(s.path().join("timeseries.csv"), "t\n0\n").unwrap();
            s.fail(error, keep_partial).unwrap();
            assert_eq!(names(&out), listing);
            assert_eq!(
                std::fs::read_to_string(out.join("FAILED")).unwrap(),
                format!("{error}\n")
            );
        }
        assert_eq!(names(&out.join("partial")), ["timeseries.csv"]);
        assert_eq!(names(root), ["out"]);
    }

    #[test]
    fn a_folder_with_foreign_files_is_refused_and_left_alone() {
        let tmp = temp_dir("staging-refuse");
        let root = tmp.path();
        std::fs::write(root.join("scene.json"), "{}").unwrap();
        match Staging::begin(root) {
            Err(OutputError::NotResultDir { why, .. }) => {
                assert!(why.contains("scene.json"), "{why}")
            }
            other => panic!("expected a refusal, got {other:?}"),
        }
        let file = root.join("scene.json");
        assert!(matches!(
            Staging::begin(&file),
            Err(OutputError::NotResultDir { .. })
        ));
        assert_eq!(names(root), ["scene.json"]);
    }

    #[test]
    fn a_dropped_staging_removes_its_partial_folder() {
        let tmp = temp_dir("staging-drop");
        let root = tmp.path();
        let out = root.join("deep").join("out");
        let s = Staging::begin(&out).unwrap();
        std::fs::write(s.path().join("steps.csv"), "x").unwrap();
        drop(s);
        assert!(names(&root.join("deep")).is_empty());
    }
}
