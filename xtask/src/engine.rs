//! `cargo xtask engine`: MuJoCo 2.2.2 built from the source Debian packages
//! (its orig tarball, fetched with `apt-get source`), for this CPU, into
//! `target/mujoco-native/lib`. Same version, same headers and bindings as
//! Debian's `libmujoco`, but compiled for x86-64-v3 with MuJoCo's own AVX
//! code paths on. A binary uses it when the loader finds it first:
//! `LD_LIBRARY_PATH=target/mujoco-native/lib`, or built with
//! `MUJOCO_LIB_DIR` set to that directory (an rpath).

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

/// The source package and the version it must be.
const PACKAGE: &str = "mujoco";
const VERSION: &str = "2.2.2";

/// The packages the library links against, and a C++ compiler.
const BUILD_PACKAGES: &[(&str, &str)] = &[
    (
        "g++",
        "the C++ compiler for MuJoCo's XML and model compiler",
    ),
    ("libccd-dev", "MuJoCo's convex collision"),
    ("liblodepng-dev", "MuJoCo's PNG textures"),
    ("libqhull-dev", "MuJoCo's convex hulls (qhull_r)"),
    ("libtinyxml2-dev", "MuJoCo's XML parser"),
    ("libtinyobjloader-dev", "MuJoCo's OBJ meshes (header only)"),
];

/// How every file is compiled: for this CPU's generation, with MuJoCo's
/// SIMD code (`mjUSEPLATFORMSIMD`: `__AVX__` alone does not turn it on).
const FLAGS: &[&str] = &[
    "-O3",
    "-march=x86-64-v3",
    "-fPIC",
    "-fvisibility=hidden",
    "-D_GNU_SOURCE",
    "-DMUJOCO_DLL_EXPORTS",
    "-DmjUSEPLATFORMSIMD",
];

/// The CPU features the build's `-march=x86-64-v3` code needs.
const CPU_FEATURES: &[&str] = &["avx2", "fma"];

/// Where the engine is built.
pub fn dir() -> PathBuf {
    crate::project_root().join("target").join("mujoco-native")
}

/// The directory of the built library.
pub fn lib_dir() -> PathBuf {
    dir().join("lib")
}

/// The CPU description the check reads: `/proc/cpuinfo`, or the file
/// `BIPED_CPUINFO` names (to try the refusal on any machine).
fn cpuinfo_path() -> PathBuf {
    std::env::var_os("BIPED_CPUINFO").map_or_else(|| "/proc/cpuinfo".into(), PathBuf::from)
}

/// Refuses a CPU without the features the build's code needs, naming them:
/// that code would crash with an illegal instruction there.
pub fn check_cpu(cpuinfo: &Path) -> Result<()> {
    let text = std::fs::read_to_string(cpuinfo)
        .with_context(|| format!("reading {}", cpuinfo.display()))?;
    let flags: Vec<&str> = text
        .lines()
        .find(|l| l.starts_with("flags"))
        .and_then(|l| l.split(':').nth(1))
        .map(|f| f.split_whitespace().collect())
        .unwrap_or_default();
    let missing: Vec<&str> = CPU_FEATURES
        .iter()
        .copied()
        .filter(|f| !flags.contains(f))
        .collect();
    if !missing.is_empty() {
        bail!(
            "this CPU lacks {} ({}): the native engine is built for x86-64-v3 and would stop with an illegal instruction here; keep Debian's engine, the default",
            missing.join(" and "),
            cpuinfo.display()
        );
    }
    Ok(())
}

/// What a build was made from and how; a library whose stamp matches is
/// not built again.
fn stamp(source_sha256: &str, compiler: &str) -> String {
    format!(
        "{{\n  \"engine\": \"native\",\n  \"version\": \"{VERSION}\",\n  \"source_sha256\": \"{source_sha256}\",\n  \"compiler\": \"{compiler}\",\n  \"flags\": \"{}\"\n}}\n",
        FLAGS.join(" ")
    )
}

fn output(program: &str, args: &[&str], dir: &Path) -> Result<String> {
    let out = Command::new(program)
        .args(args)
        .current_dir(dir)
        .output()
        .with_context(|| format!("could not start `{program}`"))?;
    if !out.status.success() {
        bail!(
            "`{program} {}` failed: {}",
            args.join(" "),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// The orig tarball's expected SHA-256, from the source package's `.dsc`.
fn expected_sha256(src: &Path) -> Result<Option<(PathBuf, String)>> {
    let Some(dsc) = std::fs::read_dir(src)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "dsc"))
    else {
        return Ok(None);
    };
    let text = std::fs::read_to_string(&dsc)?;
    let tarball = format!("{PACKAGE}_{VERSION}.orig.tar.gz");
    let sha = text
        .lines()
        .skip_while(|l| !l.starts_with("Checksums-Sha256"))
        .find(|l| l.trim_end().ends_with(&tarball))
        .and_then(|l| l.split_whitespace().next())
        .with_context(|| format!("{}: no SHA-256 for {tarball}", dsc.display()))?;
    Ok(Some((src.join(&tarball), sha.to_string())))
}

/// Fetches the source package's orig tarball through a private apt
/// directory holding Debian's `deb-src` entry (the system's may have none),
/// and checks it against the `.dsc`. Returns the tarball and its SHA-256.
fn fetch(src: &Path) -> Result<(PathBuf, String)> {
    std::fs::create_dir_all(src)?;
    if let Some((tarball, sha)) = expected_sha256(src)? {
        if tarball.exists() && sha256(&tarball)? == sha {
            return Ok((tarball, sha));
        }
    }
    let apt = dir().join("apt");
    for sub in ["lists/partial", "cache/archives/partial"] {
        std::fs::create_dir_all(apt.join(sub))?;
    }
    let sources = apt.join("sources.list");
    std::fs::write(
        &sources,
        "deb-src [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian bookworm main\n",
    )?;
    let options = [
        format!("Dir::Etc::SourceList={}", sources.display()),
        "Dir::Etc::SourceParts=/dev/null".into(),
        format!("Dir::State::Lists={}", apt.join("lists").display()),
        format!("Dir::Cache={}", apt.join("cache").display()),
    ];
    let mut args: Vec<String> = options
        .iter()
        .flat_map(|o| ["-o".into(), o.clone()])
        .collect();
    args.extend(["-q".into(), "update".into()]);
    let strs: Vec<&str> = args.iter().map(String::as_str).collect();
    crate::run("apt-get", &strs)?;
    let mut args: Vec<String> = options
        .iter()
        .flat_map(|o| ["-o".into(), o.clone()])
        .collect();
    args.extend(["-q", "source", "--download-only", PACKAGE].map(String::from));
    // The orig tarball is all the build needs; a Debian part the mirror
    // lacks fails the command but not the build.
    let status = Command::new("apt-get")
        .args(&args)
        .current_dir(src)
        .status()?;
    let (tarball, sha) = expected_sha256(src)?.with_context(|| {
        format!(
            "`apt-get source {PACKAGE}` fetched no .dsc into {}",
            src.display()
        )
    })?;
    if !tarball.exists() {
        bail!(
            "`apt-get source {PACKAGE}` ({status}) fetched no {}",
            tarball.display()
        );
    }
    let got = sha256(&tarball)?;
    if got != sha {
        bail!("{}: SHA-256 {got}, the .dsc says {sha}", tarball.display());
    }
    Ok((tarball, sha))
}

fn sha256(path: &Path) -> Result<String> {
    let out = output(
        "sha256sum",
        &[path.to_str().context("a UTF-8 path")?],
        Path::new("."),
    )?;
    Ok(out
        .split_whitespace()
        .next()
        .unwrap_or_default()
        .to_string())
}

/// Builds the engine unless a library built from the same source with the
/// same flags is there; returns the directory of `libmujoco.so`.
pub fn build() -> Result<PathBuf> {
    check_cpu(&cpuinfo_path())?;
    let (tarball, sha) = fetch_source()?;
    build_from(&tarball, &sha)
}

/// The build's packages and MuJoCo's source: the orig tarball and its
/// SHA-256 (what only the network can fail).
///
/// # Errors
/// A package cannot be installed, or the source fetched or verified.
pub fn fetch_source() -> Result<(PathBuf, String)> {
    crate::setup::ensure(BUILD_PACKAGES)?;
    fetch(&dir().join("src"))
}

/// Builds the engine from the fetched source (see [`build`]).
pub fn build_from(tarball: &Path, sha: &str) -> Result<PathBuf> {
    let src = dir().join("src");
    let compiler = output("gcc", &["-dumpfullversion"], &src)?
        .trim()
        .to_string();
    let lib = lib_dir();
    let stamp_file = lib.join("build-info.json");
    let wanted = stamp(sha, &compiler);
    let library = lib.join(format!("libmujoco.so.{VERSION}"));
    if library.exists() && std::fs::read_to_string(&stamp_file).ok().as_deref() == Some(&wanted) {
        eprintln!("engine: {} is up to date", library.display());
        return Ok(lib);
    }
    let root = src.join(format!("{PACKAGE}-{VERSION}"));
    if !root.exists() {
        crate::run(
            "tar",
            &[
                "xzf",
                tarball.to_str().context("a UTF-8 path")?,
                "-C",
                src.to_str().context("a UTF-8 path")?,
            ],
        )?;
    }
    let obj = dir().join("obj");
    let _ = std::fs::remove_dir_all(&obj);
    std::fs::create_dir_all(&obj)?;
    let mut units: Vec<(PathBuf, &str, &str)> = Vec::new();
    for (sub, ext, compiler, std) in [
        ("src/engine", "c", "gcc", "-std=c11"),
        ("src/render", "c", "gcc", "-std=c11"),
        ("src/ui", "c", "gcc", "-std=c11"),
        ("src/user", "cc", "g++", "-std=c++17"),
        ("src/xml", "cc", "g++", "-std=c++17"),
    ] {
        for entry in std::fs::read_dir(root.join(sub))? {
            let path = entry?.path();
            if path.extension().is_some_and(|e| e == ext) {
                units.push((path, compiler, std));
            }
        }
    }
    units.push((root.join("src/render/glad/glad.c"), "gcc", "-std=c11"));
    units.push((root.join("src/render/glad/loader.cc"), "g++", "-std=c++17"));
    units.sort();
    eprintln!(
        "engine: compiling {} files of MuJoCo {VERSION} with {}",
        units.len(),
        FLAGS.join(" ")
    );
    let include = |d: &str| format!("-I{}", root.join(d).display());
    let includes = [
        include("include"),
        include("src"),
        "-I/usr/include/libqhull_r".into(),
    ];
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let objects: Vec<PathBuf> = units
        .iter()
        .enumerate()
        .map(|(i, (path, _, _))| {
            obj.join(format!(
                "{i:03}-{}.o",
                path.file_stem().unwrap_or_default().to_string_lossy()
            ))
        })
        .collect();
    let failures: Vec<String> = std::thread::scope(|scope| {
        let chunks: Vec<Vec<usize>> = (0..threads)
            .map(|t| (t..units.len()).step_by(threads).collect())
            .collect();
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| {
                let (units, objects, includes) = (&units, &objects, &includes);
                scope.spawn(move || {
                    chunk
                        .into_iter()
                        .filter_map(|i| {
                            let (path, compiler, std) = &units[i];
                            let out = Command::new(compiler)
                                .args(FLAGS)
                                .arg(std)
                                .args(includes)
                                .arg("-c")
                                .arg(path)
                                .arg("-o")
                                .arg(&objects[i])
                                .output();
                            match out {
                                Ok(o) if o.status.success() => None,
                                Ok(o) => Some(format!(
                                    "{}: {}",
                                    path.display(),
                                    String::from_utf8_lossy(&o.stderr)
                                )),
                                Err(e) => Some(format!(
                                    "{}: could not start {compiler}: {e}",
                                    path.display()
                                )),
                            }
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_default())
            .collect()
    });
    if let Some(first) = failures.first() {
        bail!(
            "{} files did not compile; the first: {first}",
            failures.len()
        );
    }
    std::fs::create_dir_all(&lib)?;
    let mut link = Command::new("g++");
    link.args([
        "-shared",
        &format!("-Wl,-soname,libmujoco.so.{VERSION}"),
        "-o",
    ])
    .arg(&library)
    .args(&objects)
    .args([
        "-lccd",
        "-llodepng",
        "-lqhull_r",
        "-ltinyxml2",
        "-lm",
        "-lpthread",
    ]);
    let status = link.status().context("could not start g++")?;
    if !status.success() {
        bail!("linking {} failed ({status})", library.display());
    }
    let unversioned = lib.join("libmujoco.so");
    let _ = std::fs::remove_file(&unversioned);
    std::os::unix::fs::symlink(library.file_name().unwrap_or_default(), &unversioned)?;
    std::fs::write(&stamp_file, wanted)?;
    eprintln!("engine: built {}", library.display());
    Ok(lib)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cpu_without_avx2_is_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("xtask-cpu-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let old = dir.join("cpuinfo-old");
        std::fs::write(
            &old,
            "processor\t: 0\nflags\t\t: fpu sse sse2 ssse3 sse4_1 sse4_2 avx\n",
        )
        .unwrap();
        let error = check_cpu(&old).unwrap_err().to_string();
        assert!(
            error.contains("avx2 and fma") && error.contains("cpuinfo-old"),
            "{error}"
        );
        let new = dir.join("cpuinfo-new");
        std::fs::write(
            &new,
            "processor\t: 0\nflags\t\t: fpu sse2 avx avx2 fma bmi2\n",
        )
        .unwrap();
        assert!(check_cpu(&new).is_ok());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
