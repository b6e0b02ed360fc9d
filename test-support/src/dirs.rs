//! Temporary directories of the tests.
use tempfile::TempDir;

/// A fresh empty directory under the system temp dir, named `vamflex-TAG-…`; it and its contents are
/// removed when the returned handle is dropped (keep it alive for as long as the test uses the path).
pub fn temp_dir(tag: &str) -> TempDir {
    tempfile::Builder::new()
        .prefix(&format!("vamflex-{tag}-"))
        .tempdir()
        .unwrap_or_else(|e| panic!("creating a temporary directory for {tag}: {e}"))
}

/// Path of a file named `name` in this test process's scratch directory: one fresh temporary directory
/// shared by every test of the process, created on first use and left in the system temp dir (a static is
/// never dropped). For tests that only write small input files and read them back.
pub fn scratch_path(name: &str) -> std::path::PathBuf {
    static DIR: std::sync::OnceLock<TempDir> = std::sync::OnceLock::new();
    DIR.get_or_init(|| temp_dir("scratch")).path().join(name)
}

/// The names of the entries of `dir`, sorted (to compare a folder's listing with a literal).
pub fn sorted_names(dir: &std::path::Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("listing {}: {e}", dir.display()))
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}
