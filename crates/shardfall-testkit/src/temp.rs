//! A scratch folder per test, removed when dropped.

use std::path::PathBuf;

/// A fresh folder `<tmp>/shardfall-<name>-<pid>` (emptied first), removed on drop.
pub struct TempDir(PathBuf);

impl TempDir {
    /// Creates (or empties) the folder for `name`.
    ///
    /// # Panics
    /// When the folder cannot be created (tests only).
    #[must_use]
    pub fn new(name: &str) -> TempDir {
        let dir = std::env::temp_dir().join(format!("shardfall-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("the temporary folder can be created");
        TempDir(dir)
    }

    /// The path of `file` in the folder.
    #[must_use]
    pub fn path(&self, file: &str) -> PathBuf {
        self.0.join(file)
    }

    /// The path of `file` in the folder, as a string (for command lines).
    ///
    /// # Panics
    /// When the temporary folder's path is not UTF-8.
    #[must_use]
    pub fn str(&self, file: &str) -> String {
        self.path(file)
            .to_str()
            .expect("temporary paths are UTF-8")
            .to_string()
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
