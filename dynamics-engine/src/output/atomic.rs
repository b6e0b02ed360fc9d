//! Files and folders replaced in one step: a temporary sibling written first, then renamed over the
//! target (the same folder, so the same file system, so the rename is atomic).
use std::path::{Path, PathBuf};

/// `.NAME.TAG-PID` beside `target`.
pub(crate) fn sibling(target: &Path, tag: &str) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    target.with_file_name(format!(".{name}.{tag}-{}", std::process::id()))
}

/// `.NAME.TAG-PID-THREAD-NANOS` beside `target`: a name that no other process or thread, and no earlier
/// attempt of this one, uses (for folders that processes on several machines write beside each other).
pub(crate) fn unique_sibling(target: &Path, tag: &str) -> PathBuf {
    let name = target
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let thread = format!("{:?}", std::thread::current().id())
        .chars()
        .filter(char::is_ascii_digit)
        .collect::<String>();
    target.with_file_name(format!(
        ".{name}.{tag}-{}-{thread}-{nanos}",
        std::process::id()
    ))
}

/// Remove the file or folder `p`; nothing to do if it is absent.
pub(crate) fn remove_if_present(p: &Path) -> std::io::Result<()> {
    match std::fs::symlink_metadata(p) {
        Ok(m) if m.is_dir() => std::fs::remove_dir_all(p),
        Ok(_) => std::fs::remove_file(p),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(e),
    }
}

/// Put the complete folder `new` in place of `target`. An existing `target` is renamed to `aside` first
/// (whatever stood at `aside` is removed before), `new` is renamed in, and `aside` is removed; if renaming
/// `new` in fails, `target` is put back.
pub(crate) fn swap_in(new: &Path, target: &Path, aside: &Path) -> std::io::Result<()> {
    match std::fs::symlink_metadata(target) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => std::fs::rename(new, target),
        Err(e) => Err(e),
        Ok(_) => {
            remove_if_present(aside)?;
            std::fs::rename(target, aside)?;
            if let Err(e) = std::fs::rename(new, target) {
                let _ = std::fs::rename(aside, target);
                return Err(e);
            }
            // The new folder is in place; an old one that cannot be removed is only litter.
            let _ = std::fs::remove_dir_all(aside);
            Ok(())
        }
    }
}

/// Write `bytes` to `path` atomically: into a temporary file beside it, then renamed over it, so that a
/// reader sees the old content or the new one, never a part.
pub(crate) fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let tmp = sibling(path, "tmp");
    std::fs::write(&tmp, bytes)
        .and_then(|_| std::fs::rename(&tmp, path))
        .inspect_err(|_| {
            let _ = std::fs::remove_file(&tmp);
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn write_atomic_replaces_the_file() {
        let root = std::env::temp_dir().join(format!("vamflex-atomic-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        std::fs::create_dir_all(&root).unwrap();
        let p = root.join("summary.json");
        std::fs::write(&p, "old").unwrap();
        write_atomic(&p, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&p).unwrap(), "new");
        let left: Vec<_> = std::fs::read_dir(&root)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, ["summary.json"]);
        std::fs::remove_dir_all(root).unwrap();
    }
}
