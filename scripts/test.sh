#!/usr/bin/env bash
# The whole test suite: formatting, clippy, Rust (all crates, doc-tests), the no_std build,
# the Python tests.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
cargo build -p sins-core --no-default-features --features libm --target thumbv7em-none-eabihf
cargo test --workspace --all-features
# Every intra-doc link resolves and no unit in brackets reads as one.
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace --all-features
if python3 -c "import sins_py" 2>/dev/null; then
  python3 -m pytest -q tests
else
  echo "sins_py is not installed: run 'pip install .' first" >&2
  exit 1
fi
