#!/usr/bin/env bash
# One entry point for a fresh Debian machine (as root, PyPI + Debian reachable):
#   bash scripts/bootstrap.sh pipeline [snakemake args]   install, then run the default DAG
#   bash scripts/bootstrap.sh test [pytest args]          install, then run the test suite
#   bash scripts/bootstrap.sh install                     install only
# Installs Debian's GL libraries for headless MuJoCo, a virtual environment .venv from
# environment.lock, and the flynn package. A second run skips what is already in place.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
venv="$root/.venv"
apt_packages=(libegl1 libegl-mesa0 libgl1-mesa-dri libgles2 libgl1 libosmesa6 git)

log() { printf 'bootstrap: %s\n' "$*" >&2; }

install_debian_packages() {
  local missing=()
  for package in "${apt_packages[@]}"; do
    dpkg-query -W -f='${db:Status-Abbrev}' "$package" 2>/dev/null | grep -q '^ii' || missing+=("$package")
  done
  local python=${PYTHON:-python3}
  if ! "$python" -c 'import venv, ensurepip' >/dev/null 2>&1; then
    missing+=(python3-venv)
  fi
  [ ${#missing[@]} -eq 0 ] && return 0
  if [ "$(id -u)" -ne 0 ]; then
    log "missing Debian packages: ${missing[*]}; run as root or: sudo apt-get install ${missing[*]}"
    exit 1
  fi
  log "installing Debian packages: ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

install_venv() {
  local python=${PYTHON:-python3}
  # The stamp is the hash of everything that decides the environment's contents.
  local stamp
  stamp=$(cat environment.lock pyproject.toml | sha256sum | cut -d' ' -f1)
  if [ -x "$venv/bin/python" ] && [ "$(cat "$venv/.flynn-stamp" 2>/dev/null)" = "$stamp" ]; then
    return 0
  fi
  log "creating $venv from environment.lock (first run: a few minutes)"
  rm -rf "$venv"
  "$python" -m venv "$venv"
  "$venv/bin/python" -m pip install --quiet --upgrade pip
  # No .pyc for the 19,000 modules installed (about 80 s here): Python writes one for each
  # module a job imports, the first time it does.
  "$venv/bin/python" -m pip install --quiet --no-compile --requirement environment.lock
  "$venv/bin/python" -m pip install --quiet --no-deps --no-build-isolation --editable .
  echo "$stamp" > "$venv/.flynn-stamp"
  log "environment ready"
}

# Earlier versions put a .pth file into site-packages that ran at every start of this Python
# to pre-check --configfile overlays; nothing runs at interpreter start now (a broken overlay:
# `flynn config --configfile FILE` names its line). An environment from then loses it here.
remove_startup_hook() {
  local site_packages
  site_packages=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_path("purelib"))')
  rm -f "$site_packages/flynn-overlay-check.pth"
}

command=${1:-pipeline}
[ $# -gt 0 ] && shift
install_debian_packages
install_venv
remove_startup_hook
export PATH="$venv/bin:$PATH"
export MUJOCO_GL=${MUJOCO_GL:-egl}
case "$command" in
  install) ;;
  # Snakemake reads --configfile overlays before the workflow's code: a bad one is a traceback
  # there, and one line here.
  pipeline) python -m flynn.overlays "$@" && exec snakemake --cores 2 "$@" ;;
  test) exec python -m pytest "$@" ;;
  *) log "unknown command '$command' (expected pipeline, test or install)"; exit 2 ;;
esac
