//! Generates the MuJoCo 2.2.2 FFI from Debian's `libmujoco-dev` header and links `libmujoco`.

use std::path::{Path, PathBuf};

const HEADER: &str = "/usr/include/mujoco/mujoco.h";
const INSTALL_HINT: &str =
    "install the Debian packages with: apt-get install libmujoco-dev libclang-dev";

/// Prints one line naming what is missing and which packages bring it, then stops the build.
fn fail(what: &str) -> ! {
    eprintln!("error: {what}; {INSTALL_HINT}");
    std::process::exit(1);
}

/// Embeds the commit being built (`SNAKEGAIT_GIT_COMMIT`, read by `records::manifest`), so a
/// manifest records the code that ran, not the repository its user happens to stand in.
fn embed_git_commit() {
    let git = |args: &[&str]| {
        std::process::Command::new("git")
            .args(args)
            .output()
            .ok()
            .filter(|out| out.status.success())
            .map(|out| String::from_utf8_lossy(&out.stdout).trim().to_string())
    };
    if let Some(commit) = git(&["rev-parse", "HEAD"]) {
        println!("cargo:rustc-env=SNAKEGAIT_GIT_COMMIT={commit}");
    }
    // Only files that exist are watched: cargo reruns a build script that watches a missing
    // file on every build, which recompiled the whole crate on each no-op build in a repository
    // without `packed-refs` (a branch packed later drops its loose file, and its next build
    // watches `packed-refs` instead).
    let watch = |path: String| {
        if Path::new(&path).exists() {
            println!("cargo:rerun-if-changed={path}");
        }
    };
    for file in ["HEAD", "packed-refs"] {
        if let Some(path) = git(&["rev-parse", "--git-path", file]) {
            watch(path);
        }
    }
    if let Some(branch) = git(&["symbolic-ref", "-q", "HEAD"]) {
        if let Some(path) = git(&["rev-parse", "--git-path", &branch]) {
            watch(path);
        }
    }
}

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed={HEADER}");
    embed_git_commit();
    if !Path::new(HEADER).exists() {
        fail(&format!("MuJoCo header {HEADER} not found"));
    }
    println!("cargo:rustc-link-lib=dylib=mujoco");

    // bindgen panics when libclang is absent; keep its backtrace out of the one-line message.
    std::panic::set_hook(Box::new(|_| {}));
    let bindings = std::panic::catch_unwind(|| {
        bindgen::Builder::default()
            .header(HEADER)
            .clang_arg("-I/usr/include/mujoco")
            .allowlist_function("mj.*")
            .allowlist_type("mj.*")
            .allowlist_var("mj.*")
            // MuJoCo reports fatal errors by calling `mju_user_error`, which must not return;
            // ours unwinds back to the Rust caller, so every entry point is declared unwinding.
            .override_abi(bindgen::Abi::CUnwind, "mj.*")
            .default_enum_style(bindgen::EnumVariation::Consts)
            .prepend_enum_name(false)
            .derive_default(true)
            .layout_tests(false)
            .generate_comments(false)
            .generate()
    });
    let bindings = match bindings {
        Ok(Ok(bindings)) => bindings,
        Ok(Err(err)) => fail(&format!("bindgen could not parse {HEADER} ({err})")),
        Err(_) => fail("libclang could not be loaded for bindgen"),
    };
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    bindings
        .write_to_file(out.join("mujoco_ffi.rs"))
        .unwrap_or_else(|err| fail(&format!("cannot write the generated bindings ({err})")));
}
