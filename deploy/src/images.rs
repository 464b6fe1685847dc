//! `teleop images`: one container image per process binary, built here from the workspace's own
//! binaries, with no registry: each image is `FROM scratch` holding the binary and the shared
//! libraries `ldd` lists for it (libc, libm, libgcc_s, the loader), nothing else.

use crate::group::binary;
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::process::Command;

/// `(image, binary)` for every service of the compose experiments.
pub const IMAGES: [(&str, &str); 5] = [
    ("sim-arm", "sim-arm"),
    ("master-station", "master-station"),
    ("slave-station", "slave-station"),
    ("router", "teleop-router"),
    ("link", "teleop-link"),
];

pub const REPOSITORY: &str = "itasc-teleop";

pub fn image_name(image: &str) -> String {
    format!("{REPOSITORY}/{image}:latest")
}

/// The shared libraries of `exe`, from `ldd` (absolute paths).
pub fn libraries(exe: &Path) -> Result<Vec<PathBuf>> {
    let out = Command::new("ldd").arg(exe).output().context("running ldd (is it installed?)")?;
    if !out.status.success() {
        bail!("ldd {}: {}", exe.display(), String::from_utf8_lossy(&out.stderr).trim());
    }
    let mut libs = Vec::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        // "libc.so.6 => /lib/x86_64-linux-gnu/libc.so.6 (0x...)" or "/lib64/ld-linux-x86-64.so.2 (0x...)"
        let path = match line.split_once("=>") {
            Some((_, rest)) => rest.split_whitespace().next(),
            None => line.split_whitespace().next(),
        };
        if let Some(p) = path.filter(|p| p.starts_with('/')) {
            libs.push(PathBuf::from(p));
        }
    }
    Ok(libs)
}

fn copy_into(root: &Path, file: &Path, dest: &Path) -> Result<()> {
    let target = root.join(dest.strip_prefix("/").unwrap_or(dest));
    if let Some(parent) = target.parent() {
        std::fs::create_dir_all(parent)?;
    }
    // follow symlinks: the image gets the file under the name the loader asks for
    std::fs::copy(file, &target).with_context(|| format!("copying {} into the image", file.display()))?;
    Ok(())
}

/// Build one image from `exe`; `work` is a scratch folder for its context.
pub fn build_image(image: &str, exe: &Path, work: &Path) -> Result<()> {
    let ctx = work.join(image);
    let _ = std::fs::remove_dir_all(&ctx);
    let root = ctx.join("rootfs");
    let name = exe.file_name().context("binary has no name")?.to_string_lossy().to_string();
    copy_into(&root, exe, &Path::new("/bin").join(&name))?;
    for lib in libraries(exe)? {
        copy_into(&root, &lib, &lib)?;
    }
    std::fs::create_dir_all(root.join("tmp"))?;
    std::fs::write(
        ctx.join("Dockerfile"),
        format!("FROM scratch\nCOPY rootfs/ /\nENTRYPOINT [\"/bin/{name}\"]\nLABEL org.opencontainers.image.title=\"{image}\"\n"),
    )?;
    let tag = image_name(image);
    let out = Command::new("docker")
        .args(["build", "-q", "-t", &tag])
        .arg(&ctx)
        .output()
        .context("running docker build (is Docker installed and running?)")?;
    if !out.status.success() {
        bail!("docker build of {tag}: {}", String::from_utf8_lossy(&out.stderr).trim());
    }
    Ok(())
}

/// Build every image from the current binaries (built first when run through cargo).
pub fn build_all() -> Result<Vec<String>> {
    let work = std::env::temp_dir().join(format!("itasc-teleop-images-{}", std::process::id()));
    let mut built = Vec::new();
    let result = (|| {
        for (image, bin) in IMAGES {
            let exe = binary(bin)?;
            build_image(image, &exe, &work)?;
            eprintln!("[teleop] image {} from {}", image_name(image), exe.display());
            built.push(image_name(image));
        }
        Ok(())
    })();
    let _ = std::fs::remove_dir_all(&work);
    result.map(|_| built)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ldd_lists_the_loader_and_libc() {
        let exe = std::env::current_exe().unwrap();
        let libs = libraries(&exe).unwrap();
        assert!(libs.iter().any(|l| l.to_string_lossy().contains("libc.so")), "{libs:?}");
        assert!(libs.iter().any(|l| l.to_string_lossy().contains("ld-linux")), "{libs:?}");
    }
}
