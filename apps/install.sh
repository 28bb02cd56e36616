#!/usr/bin/env bash
# Creates .venv with Python 3.12 and installs quad_drake into it (editable, with the test
# tools): the README's first command runs this. Python 3.12 is found as `python3.12`, as a
# pyenv version that is installed but not selected, or through uv.
set -euo pipefail
cd "$(dirname "$0")/.."

find_python() {
  if python3.12 -c 'import sys; assert sys.version_info[:2] == (3, 12)' > /dev/null 2>&1; then
    command -v python3.12
    return
  fi
  if command -v pyenv > /dev/null 2>&1; then
    local version
    version="$(pyenv versions --bare | grep -E '^3\.12(\.[0-9]+)?$' | tail -n 1 || true)"
    if [ -n "$version" ]; then
      echo "$(pyenv root)/versions/$version/bin/python3.12"
      return
    fi
  fi
  if command -v uv > /dev/null 2>&1; then
    uv python find 3.12 2> /dev/null && return
  fi
  return 1
}

python="$(find_python)" || {
  echo "install: Python 3.12 not found (tried python3.12, pyenv and uv); install it first" >&2
  exit 2
}
echo "install: using $python ($("$python" --version))"
"$python" -m venv .venv
.venv/bin/pip install --quiet --upgrade pip
.venv/bin/pip install --quiet -e ".[test]"
.venv/bin/python -m quad_drake.simulation.compile_kernels
