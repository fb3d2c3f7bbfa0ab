#!/usr/bin/env bash
# Set up the development environment: a Python >= 3.11 virtualenv in .venv with numpy, pandas,
# pyarrow, matplotlib, pytest, maturin, the GUI server (fastapi, uvicorn, python-multipart) and its
# test tools (httpx2, playwright), and the couplersim package with its compiled core built in release mode
# and installed into it (editable: Python changes take effect without a rebuild; Rust changes
# need this script again). Idempotent: safe to run again on an existing .venv.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT="$(pwd)"
VENV="$ROOT/.venv"

say() { printf '[setup] %s\n' "$*" >&2; }

# --- pick a Python >= 3.11
pick_python() {
    local c
    for c in "${PYTHON:-}" python3.11 python3.12 python3.13 python3; do
        [ -n "$c" ] || continue
        if command -v "$c" >/dev/null 2>&1 &&
            "$c" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' 2>/dev/null; then
            echo "$c"
            return 0
        fi
    done
    return 1
}

# --- the virtualenv (re-created when missing or broken)
if [ -x "$VENV/bin/python" ] &&
    "$VENV/bin/python" -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else 1)' 2>/dev/null; then
    say "using existing $VENV ($("$VENV/bin/python" --version))"
else
    PY="$(pick_python)" || { say "error: Python >= 3.11 is required (set PYTHON=/path/to/python3.11)"; exit 1; }
    [ -e "$VENV" ] && { say "removing unusable $VENV"; rm -rf "$VENV"; }
    say "creating $VENV with $PY ($("$PY" --version))"
    "$PY" -m venv "$VENV"
fi

# --- Python dependencies (already-satisfied requirements are not fetched again)
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check numpy pandas pyarrow matplotlib pytest scipy "maturin>=1.5,<2" \
    fastapi uvicorn python-multipart httpx2 playwright

# --- Rust toolchain
command -v cargo >/dev/null 2>&1 || { say "error: cargo (Rust) is required: https://rustup.rs"; exit 1; }

# --- build the extension (release) and install the package into the venv
say "building and installing couplersim (release)"
export VIRTUAL_ENV="$VENV"
export PATH="$VENV/bin:$PATH"
unset CONDA_PREFIX || true
"$VENV/bin/maturin" develop --release >&2 || { say "error: maturin develop failed"; exit 1; }
"$VENV/bin/python" -c 'import couplersim, couplersim._core; print("[setup] couplersim", couplersim.__version__, "ready:", couplersim.__file__)' >&2
[ -x "$VENV/bin/couplersim" ] || { say "error: the couplersim command was not installed"; exit 1; }
say "done: run .venv/bin/couplersim example"
