//! Shared by the `fem` command's integration tests: a temporary folder per test.

use std::path::PathBuf;

/// A temporary folder, removed when dropped (also when a test fails).
pub struct Dir(pub PathBuf);

impl Dir {
    /// A new, empty folder named after the test file's `kind`, the test's `tag` and the process.
    pub fn new(kind: &str, tag: &str) -> Self {
        let d = std::env::temp_dir().join(format!("fem-{kind}-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Dir(d)
    }

    /// Writes `text` to the file `name` in the folder; returns its path.
    #[allow(dead_code)] // not every test file writes files through it
    pub fn file(&self, name: &str, text: &str) -> PathBuf {
        let p = self.0.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for Dir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
