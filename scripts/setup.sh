#!/usr/bin/env bash
# Installs the system packages granular needs, when they are missing. Run as root it uses apt-get;
# otherwise it prints what to install. Idempotent and quiet when everything is present.
set -euo pipefail
# mesa-vulkan-drivers: the lavapipe software Vulkan driver the GPU backend is tested on.
packages=(pkg-config fonts-dejavu-core libhdf5-dev python3-venv mesa-vulkan-drivers libvulkan1)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    echo "setup: installing ${missing[*]}" >&2
    DEBIAN_FRONTEND=noninteractive apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  else
    echo "setup: please install: sudo apt-get install ${missing[*]}" >&2
    exit 1
  fi
fi
command -v cargo >/dev/null || { echo "setup: cargo not found: install Rust (https://rustup.rs)" >&2; exit 1; }
# cargo-nextest runs the test binaries side by side, each test in its own process (make test).
if ! cargo nextest --version >/dev/null 2>&1; then
  echo "setup: installing cargo-nextest (cargo install --locked cargo-nextest)" >&2
  cargo install --locked --quiet cargo-nextest
fi

# Python tools the end-to-end tests read the results with (h5py, vtk), and those that build and
# test the Python package (maturin, pytest, dask.distributed). A virtual environment in .venv/
# (git-ignored); nothing is installed when it is complete.
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="$root/.venv"
if ! "$venv/bin/python" -c "import h5py, vtkmodules.vtkIOXML, pytest, dask.distributed, nbclient, ipykernel, matplotlib" >/dev/null 2>&1 \
  || [ ! -x "$venv/bin/maturin" ]; then
  echo "setup: creating $venv with tests/python/requirements.txt" >&2
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$root/tests/python/requirements.txt"
fi
