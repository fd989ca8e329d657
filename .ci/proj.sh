#!/usr/bin/env bash
# Tests of the `proj` cargo feature (PROJ-backed --track-crs and the
# cross-check of the built-in geodesy against PROJ) on a fresh Debian 12.
#
# Why these packages: Debian 12 ships PROJ 9.1, older than the 9.6.2 that
# proj-sys 0.27 requires, so proj-sys's build script finds no usable system
# PROJ through pkg-config and builds the PROJ 9.6.2 source it vendors
# (static, no network, no TIFF, no curl). That build needs cmake, a C++
# compiler and make, the sqlite3 program (PROJ's build generates proj.db
# with it) and the SQLite headers and library (libsqlite3-sys links the
# system one). The Rust bindings are pre-generated, so no libclang.
#
# Idempotent and non-interactive: packages already present are not touched;
# apt runs only when something is missing. Needs root (CI runs as root).
# Cost measured on a 2-core Debian 12 machine shared with other builds
# (load average up to 4.7): 7 min 3 s from an empty target dir, which
# includes apt (~10 s for cmake), PROJ 9.6.2 and every rangefit
# dependency; a rerun with the target dir kept takes ~2 s.
# PROJ finds its proj.db at run time under the build's OUT_DIR (compiled in),
# so the tests need no PROJ_DATA; a binary copied elsewhere would.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(cmake g++ make pkg-config sqlite3 libsqlite3-dev)
missing=()
for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing+=("$p")
    fi
done
if ((${#missing[@]})); then
    echo "proj.sh: installing ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

start=$(date +%s)
# Library unit tests of the geodesy module (incl. projected.rs), its doc
# examples, and the integration tests that compare against PROJ / pyproj.
cargo test --release --features proj --lib geodesy::
cargo test --release --features proj --doc geodesy
# The proj modules of the one integration-test binary (tests/it/), with the
# built-in geodesy tests they are compared with: filters on module paths.
cargo test --release --features proj --test it -- geodesy:: geodesy_proj:: track_crs::
echo "proj.sh: feature build and tests took $(($(date +%s) - start)) s"
