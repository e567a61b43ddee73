//! Puts the memory layout where cortex-m-rt's `link.x` finds it (as `memory.x`), and rebuilds
//! when it or the stream changes: the paper's model (the default) links with `memory-128k.x`
//! (RAM limited to 128 kB, the part it is meant to fit), the `joint` feature with `memory-4m.x`
//! (the board's 4 MB: the Joint model needs about 336 kB). Neither is named `memory.x` in the
//! package root: the linker looks in its working directory first, and would take that one.

use std::{env, fs, path::PathBuf};

fn main() {
    let out = PathBuf::from(env::var_os("OUT_DIR").expect("cargo sets OUT_DIR"));
    let layout = if env::var_os("CARGO_FEATURE_JOINT").is_some() {
        "memory-4m.x"
    } else {
        "memory-128k.x"
    };
    fs::copy(layout, out.join("memory.x")).expect("the memory layouts are in the package root");
    println!("cargo:rustc-link-search={}", out.display());
    println!("cargo:rerun-if-changed=memory-4m.x");
    println!("cargo:rerun-if-changed=memory-128k.x");
    println!("cargo:rerun-if-changed=data/session.bin");
}
