#!/usr/bin/env bash
# Make ./.venv with a Python >= 3.12 and install mjx-atron into it (editable).
#   bash setup.sh          the package (with CUDA jax and warp-lang when an NVIDIA GPU answers)
#   bash setup.sh --test   the package and what the tests need
set -euo pipefail
cd "$(dirname "$0")"

ok() { "$1" -c 'import sys; sys.exit(sys.version_info < (3, 12))' >/dev/null 2>&1; }

find_python() {
  local c v
  # Prefer 3.12 (what the GPU machines run), then any newer one.
  for c in ${PYTHON:-} python3.12 python3 python3.13 python3.14; do
    if command -v "$c" >/dev/null 2>&1 && ok "$c"; then command -v "$c"; return; fi
  done
  # pyenv installs that are not active (e.g. python3 is 3.11, 3.12.1 installed beside it)
  local root="${PYENV_ROOT:-$HOME/.pyenv}"
  if command -v pyenv >/dev/null 2>&1; then
    root="$(pyenv root 2>/dev/null || echo "$root")"
  fi
  for c in $(ls -d "$root"/versions/3.12*/bin/python3 2>/dev/null | sort -rV) \
           $(ls -d "$root"/versions/*/bin/python3 2>/dev/null | sort -rV); do
    if ok "$c"; then echo "$c"; return; fi
  done
  return 1
}

extras="test"
[ "${1:-}" = "--test" ] || extras=""
if command -v nvidia-smi >/dev/null 2>&1 && nvidia-smi -L >/dev/null 2>&1; then
  extras="${extras:+$extras,}cuda,warp"  # an NVIDIA GPU: CUDA jax and MuJoCo Warp (--engine warp)
fi

if [ ! -x .venv/bin/python ] || ! ok .venv/bin/python; then
  py=$(find_python) || { echo "setup.sh: no Python >= 3.12 found (jax 0.11 needs it); install one or set PYTHON=/path/to/python3.12" >&2; exit 2; }
  echo "setup.sh: making .venv with $py ($("$py" -V 2>&1))" >&2
  rm -rf .venv
  "$py" -m venv .venv
fi

stamp=".venv/.mjx-atron-installed"
want="$(cat pyproject.toml | sha1sum | cut -d' ' -f1) ${extras}"
if [ ! -f "$stamp" ] || ! grep -qxF "$want" "$stamp"; then
  .venv/bin/python -m pip install -q --upgrade pip >&2
  .venv/bin/python -m pip install -q -e ".${extras:+[$extras]}" >&2
  echo "$want" > "$stamp"
fi
echo "setup.sh: ready: .venv/bin/mjx-atron ($(.venv/bin/python -c 'import jax; print("jax", jax.__version__, "on", jax.default_backend())'))" >&2
