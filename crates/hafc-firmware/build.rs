//! With the `qemu` feature: puts `memory.x` (the mps2-an386 map) on the
//! linker path and checks that the input sequence
//! (`$HAFC_REPLAY_DIR/inputs.bin`, written by the `firmware_replay` example
//! of hafc-sim) is there. Without it (a board's firmware, which brings its
//! own memory map) there is nothing to do.
use std::path::PathBuf;
use std::{env, fs};

fn main() {
    println!("cargo:rerun-if-env-changed=CARGO_FEATURE_QEMU");
    if env::var_os("CARGO_FEATURE_QEMU").is_none() {
        return;
    }
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    fs::copy("memory.x", out.join("memory.x")).expect("memory.x is readable");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory.x");
    println!("cargo:rerun-if-changed=src/config.rs");
    println!("cargo:rerun-if-env-changed=HAFC_REPLAY_DIR");
    let Some(dir) = env::var_os("HAFC_REPLAY_DIR") else {
        panic!(
            "HAFC_REPLAY_DIR is not set: it names the directory with inputs.bin; \
             scripts/firmware-report writes it and builds this crate"
        );
    };
    let p = PathBuf::from(dir).join("inputs.bin");
    if !p.is_file() {
        panic!("HAFC_REPLAY_DIR: {} is missing", p.display());
    }
    println!("cargo:rerun-if-changed={}", p.display());
}
