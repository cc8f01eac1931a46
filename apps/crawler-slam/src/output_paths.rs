//! Early checks of output paths, so that a long run does not fail at its end.

use anyhow::{Context, Result, bail};
use std::path::Path;

/// Fails when `path`'s folder does not exist or `path` is a folder.
pub fn check_output_file(path: &Path) -> Result<()> {
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !parent.is_dir() {
        bail!("cannot write {}: folder {} does not exist", path.display(), parent.display());
    }
    if path.is_dir() {
        bail!("cannot write {}: it is a folder", path.display());
    }
    Ok(())
}

/// Creates `dir` (and its parents) and proves it writable with a probe file. Refuses a folder that
/// already holds `marker` (the results of an earlier run) unless `force`.
pub fn prepare_output_dir(dir: &Path, marker: &str, force: bool) -> Result<()> {
    if dir.join(marker).exists() && !force {
        bail!("{} already holds results ({marker}); choose another folder or pass --force", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create output folder {}", dir.display()))?;
    let probe = dir.join(".write-probe");
    std::fs::write(&probe, b"").with_context(|| format!("cannot write into output folder {}", dir.display()))?;
    std::fs::remove_file(&probe).ok();
    Ok(())
}
