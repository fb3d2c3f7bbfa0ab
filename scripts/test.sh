#!/usr/bin/env bash
# Set up (scripts/setup.sh), then run all tests: the Rust workspace tests (core and binding)
# and the Python tests. Both suites run even when the first fails; exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

./scripts/setup.sh

# Debian packages some tests need, installed with apt-get when missing:
#   need_debian PROGRAM PACKAGE WHAT-NEEDS-IT
need_debian() {
    command -v "$1" >/dev/null 2>&1 && return 0
    echo "[test] installing $2 ($1) with apt-get: $3" >&2
    if command -v apt-get >/dev/null 2>&1; then
        export DEBIAN_FRONTEND=noninteractive
        apt-get install -y -q "$2" >&2 || { apt-get update -q >&2 && apt-get install -y -q "$2" >&2; } ||
            echo "[test] warning: could not install $2; $3 will fail" >&2
    else
        echo "[test] warning: $1 missing and no apt-get; $3 will fail" >&2
    fi
}
need_debian pdftoppm poppler-utils "the PDF rendering test (tests/python/test_report.py)"
# Playwright drives Debian's chromium in the GUI's browser tests (in CI they fail rather than skip without it)
need_debian /usr/bin/chromium chromium "the GUI browser tests (tests/python/test_gui_browser.py)"

# the build environment maturin uses, so cargo shares pyo3's build configuration with it
# instead of rebuilding pyo3 (and again at the next setup)
export VIRTUAL_ENV="$(pwd)/.venv"
export PYO3_PYTHON="$VIRTUAL_ENV/bin/python"
export PYTHON_SYS_EXECUTABLE="$PYO3_PYTHON"
export PYO3_ENVIRONMENT_SIGNATURE="$("$PYO3_PYTHON" -c 'import sys, platform; print(f"{sys.implementation.name}-{sys.version_info.major}.{sys.version_info.minor}-{platform.architecture()[0]}")')"
export PYO3_BUILD_EXTENSION_MODULE=1

failed=()

echo "[test] cargo test --workspace --release" >&2
cargo test --workspace --release --no-fail-fast || failed+=("cargo test")

echo "[test] pytest tests/python" >&2
.venv/bin/python -m pytest -q tests/python || failed+=("pytest")

if [ ${#failed[@]} -gt 0 ]; then
    echo "[test] FAILED: ${failed[*]}" >&2
    exit 1
fi
echo "[test] all tests passed" >&2
