//! Records which source a build came from, for the provenance of every run
//! (`run.build` in the JSON of the `geom` commands, `mg:softwareBuild` of
//! the software node in every plan graph): the git commit of the checkout,
//! or "unknown" outside one. Uncommitted changes are not
//! detected (that would mean re-running on every edit).

use std::path::Path;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok().filter(|o| o.status.success())?;
    Some(String::from_utf8_lossy(&out.stdout).trim().to_string()).filter(|s| !s.is_empty())
}

fn main() {
    let commit = git(&["rev-parse", "HEAD"]).filter(|c| c.len() == 40 && c.bytes().all(|b| b.is_ascii_hexdigit()));
    println!("cargo:rustc-env=METROGRAPH_BUILD={}", commit.as_deref().unwrap_or("unknown"));
    // Re-run when the checked-out commit moves: HEAD, the branch it names
    // (loose or packed). Only paths that exist, since a missing one would
    // re-run the script on every build.
    println!("cargo:rerun-if-changed=build.rs");
    if let Some(dir) = git(&["rev-parse", "--git-dir"]) {
        let dir = Path::new(&dir);
        let mut watch = vec![dir.join("HEAD"), dir.join("packed-refs")];
        if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watch.push(dir.join(branch));
        }
        for p in watch.iter().filter(|p| p.exists()) {
            println!("cargo:rerun-if-changed={}", p.display());
        }
    }
}
