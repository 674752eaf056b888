//! Names the git revision the binary is built from, for `bench`'s results:
//! `DOORSTEP_GIT_REVISION` is `git rev-parse --short HEAD`, and is left unset
//! where there is no git or no repository (a source tarball), which the code
//! reports as "unknown". The build never fails for want of git.

use std::path::Path;
use std::process::Command;

/// `git ARGS` run in this crate's folder, its trimmed output when it succeeds.
fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let text = String::from_utf8(out.stdout).ok()?;
    let text = text.trim();
    (!text.is_empty()).then(|| text.to_string())
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    let Some(revision) = git(&["rev-parse", "--short", "HEAD"]) else {
        return;
    };
    println!("cargo:rustc-env=DOORSTEP_GIT_REVISION={revision}");
    // Build again when HEAD moves: a commit changes the branch's ref (loose,
    // or packed after `git gc`), a checkout changes HEAD itself. A worktree
    // keeps HEAD in its own git dir and the refs in the common one.
    let git_dir = git(&["rev-parse", "--git-dir"]);
    let common_dir = git(&["rev-parse", "--git-common-dir"]);
    let mut watched = Vec::new();
    if let Some(dir) = &git_dir {
        watched.push(Path::new(dir).join("HEAD"));
    }
    if let Some(common) = &common_dir {
        let common = Path::new(common);
        watched.push(common.join("packed-refs"));
        if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
            watched.push(common.join(branch));
        }
    }
    // Cargo reruns a script on every build while a watched file is missing.
    for path in watched.iter().filter(|p| p.exists()) {
        println!("cargo:rerun-if-changed={}", path.display());
    }
}
