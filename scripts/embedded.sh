#!/usr/bin/env bash
# The session controller on an emulated Cortex-M4F: builds examples/embedded for
# thumbv7em-none-eabihf with the paper's and the default (Joint) model, runs each under QEMU
# (mps2-an386) on the recorded session in its flash, and checks the printed calibration and
# attitude against the host's run of the same code on the same stream
# (crates/sins-rig/tests/embedded_stream.rs), and the RAM each needs from its report (static
# data + the stack's largest painted peak): the Paper firmware is linked with RAM limited to
# 128 kB (examples/embedded/memory-128k.x) and must fit it. Exits non-zero when the firmware
# fails, QEMU is missing, a number differs beyond the stated tolerance, or the Paper firmware
# needs more than 128 kB of RAM.
#
# Needs: the Debian package qemu-system-arm (qemu-system-arm), the rustup target
# thumbv7em-none-eabihf; the firmware's crates from crates.io (cortex-m, cortex-m-rt,
# cortex-m-semihosting, cortex-m-stack, static_cell, panic-halt; pinned in its Cargo.lock).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
command -v qemu-system-arm >/dev/null || {
  echo "qemu-system-arm is missing (apt-get install qemu-system-arm)" >&2
  exit 1
}
out="$root/target/embedded"
mkdir -p "$out"
for model in paper joint; do
  features=()
  [ "$model" = joint ] && features=(--features joint)
  (cd examples/embedded && cargo build --release --locked "${features[@]}")
  # QEMU exits with the firmware's semihosting status: 0 only when the session ran to the end.
  # The run takes seconds; a firmware whose stack runs out of its RAM faults and hangs (as
  # the one that built its controller by value did in the 128 kB layout): the timeout ends it.
  (cd examples/embedded && timeout 300 cargo run --release --locked "${features[@]}") \
    >"$out/firmware-$model.txt"
  cat "$out/firmware-$model.txt"
  # The sections: flash is .vector_table + .text + .rodata (the stream is 359 kB of it) +
  # .data; RAM is .data + .bss + .uninit and the stack.
  size -A "examples/embedded/target/thumbv7em-none-eabihf/release/sins-embedded" |
    grep -Ev '^\.(debug|comment|ARM)'
done
SINS_EMBEDDED_REPORT_PAPER="$out/firmware-paper.txt" \
  SINS_EMBEDDED_REPORT_JOINT="$out/firmware-joint.txt" \
  cargo test -p sins-rig --test embedded_stream -- --nocapture --test-threads 1
