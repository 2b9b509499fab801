#!/usr/bin/env bash
# Set up hpf_pin on a fresh machine: a virtual environment in .venv with the package.
#   bash scripts/setup.sh          the package, its dependencies and the study tools (Optuna, pyarrow; PyPI wheels)
#   bash scripts/setup.sh --test   also pytest, ruff and hypothesis, and Debian's chromium for the viewer test
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
test_deps=0
for arg in "$@"; do
  case "$arg" in
    --test) test_deps=1 ;;
    *) echo "setup.sh: unknown option $arg (allowed: --test)" >&2; exit 2 ;;
  esac
done
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
if [ "$test_deps" = 1 ]; then
  .venv/bin/python -m pip install -q -e ".[study,test]"
  if ! command -v chromium >/dev/null 2>&1; then
    SUDO=""
    [ "$(id -u)" = 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq chromium >/dev/null
  fi
else
  .venv/bin/python -m pip install -q -e ".[study]"
fi
echo "setup.sh: ready (.venv)"
