#!/usr/bin/env bash
# The Python package's tests (make test): builds the wheel with maturin in the release profile
# (the crates the test build made are reused), installs it into .venv/ and runs pytest on
# python/tests against it and the `granular` binary of the same build.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="$root/.venv"
cd "$root"
rm -rf target/wheels
"$venv/bin/maturin" build --release --quiet --auditwheel skip -m python/Cargo.toml --out target/wheels
"$venv/bin/pip" install --quiet --disable-pip-version-check --force-reinstall --no-deps target/wheels/granular-*.whl
# The binary of the same build: `cargo nextest run --workspace --release` made it (building it
# alone, `-p granular-cli`, would resolve other features and compile a second variant).
test -x target/release/granular || cargo build --release --quiet --bin granular
cd python/tests
GRANULAR_BIN="$root/target/release/granular" "$venv/bin/python" -m pytest -q -p no:cacheprovider "$@"
