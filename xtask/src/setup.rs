//! Installs the Debian packages the project needs, when they are missing.
//!
//! As root with `apt-get` available, missing packages are installed; otherwise
//! (or with `BIPED_NO_INSTALL=1`) the exact command to run is printed and the
//! task fails.

use anyhow::{bail, Result};
use std::process::Command;

/// Every Debian package the project uses, with what it is for.
const PACKAGES: &[(&str, &str)] = &[
    ("libmujoco-dev", "the MuJoCo 2.2.2 library and headers"),
    ("libclang-dev", "bindgen, for `cargo xtask codegen`"),
    ("fonts-dejavu-core", "the font of the figures"),
    (
        "libegl1",
        "EGL, loaded at run time for headless rendering (`biped render`)",
    ),
    (
        "libegl-mesa0",
        "Mesa's EGL: the surfaceless platform (no display needed)",
    ),
    (
        "libgl1-mesa-dri",
        "Mesa's OpenGL drivers (llvmpipe renders on the CPU)",
    ),
    (
        "ffmpeg",
        "MP4 output of `biped render`, and ffprobe for its tests",
    ),
    (
        "slurm-wlm",
        "Slurm, for `biped study --executor slurm` and the single-node cluster its test starts",
    ),
    ("munge", "Slurm's authentication"),
];

fn installed(package: &str) -> bool {
    Command::new("dpkg-query")
        .args(["-W", "-f=${Status}", package])
        .output()
        .map(|o| {
            o.status.success()
                && String::from_utf8_lossy(&o.stdout).contains("install ok installed")
        })
        .unwrap_or(false)
}

fn is_root() -> bool {
    Command::new("id")
        .arg("-u")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
        .unwrap_or(false)
}

/// Installs what is missing of the project's packages, or says how to.
pub fn run() -> Result<()> {
    ensure(PACKAGES)
}

/// Installs what is missing of `packages` (name, what it is for), or says how to.
pub fn ensure(packages: &[(&str, &str)]) -> Result<()> {
    let missing: Vec<&str> = packages
        .iter()
        .map(|(p, _)| *p)
        .filter(|p| !installed(p))
        .collect();
    if missing.is_empty() {
        eprintln!("setup: all {} packages present", packages.len());
        return Ok(());
    }
    for (package, why) in packages.iter().filter(|(p, _)| missing.contains(p)) {
        eprintln!("setup: missing {package} ({why})");
    }
    let command = format!(
        "apt-get install -y --no-install-recommends {}",
        missing.join(" ")
    );
    let may_install = is_root() && std::env::var_os("BIPED_NO_INSTALL").is_none();
    if !may_install {
        bail!("missing Debian packages; run:\n  sudo apt-get update && sudo {command}");
    }
    crate::run("apt-get", &["update", "-q"])?;
    let mut args = vec!["install", "-y", "-q", "--no-install-recommends"];
    args.extend(&missing);
    crate::run("apt-get", &args)
}
