#!/usr/bin/env bash
# Set up (scripts/setup.sh), then run all tests: the Rust workspace tests (core and binding)
# and the Python tests. Both suites run even when the first fails; exits non-zero on any failure.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

./scripts/setup.sh

# pdftoppm (Debian poppler-utils) renders the report PDF in tests/python/test_report.py
if ! command -v pdftoppm >/dev/null 2>&1; then
    echo "[test] installing poppler-utils (pdftoppm) with apt-get" >&2
    if command -v apt-get >/dev/null 2>&1; then
        export DEBIAN_FRONTEND=noninteractive
        apt-get install -y -q poppler-utils >&2 || { apt-get update -q >&2 && apt-get install -y -q poppler-utils >&2; } ||
            echo "[test] warning: could not install poppler-utils; the PDF rendering test will fail" >&2
    else
        echo "[test] warning: pdftoppm missing and no apt-get; the PDF rendering test will fail" >&2
    fi
fi

# Chromium (Debian's chromium package) for the browser tests of the GUI, tests/python/test_gui_browser.py
# (driven by Playwright; in CI they fail rather than skip without it)
if [ ! -x /usr/bin/chromium ]; then
    echo "[test] installing chromium with apt-get (browser tests of the GUI)" >&2
    if command -v apt-get >/dev/null 2>&1; then
        export DEBIAN_FRONTEND=noninteractive
        apt-get install -y -q chromium >&2 || { apt-get update -q >&2 && apt-get install -y -q chromium >&2; } ||
            echo "[test] warning: could not install chromium; the GUI browser tests will be skipped (fail in CI)" >&2
    else
        echo "[test] warning: /usr/bin/chromium missing and no apt-get; the GUI browser tests will be skipped (fail in CI)" >&2
    fi
fi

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
